#pragma once

#include <string_view>
#include <vector>

namespace msact::viewer {

/// One file of the page (services/viewer/web/), compiled into the binary so the viewer serves
/// its page from wherever it runs, with nothing to install beside it.
struct WebAsset {
  std::string_view path;          ///< URL path, e.g. "/viewer.js"; "/" is index.html
  std::string_view content_type;  ///< e.g. "text/html"; all are UTF-8
  std::string_view body;
};

/// Every file of the page.
const std::vector<WebAsset>& WebAssets();

}  // namespace msact::viewer
