#include <ostream>

#include "services/recorder/app.h"

namespace msact::recorder {

int RunBench(RecorderBenchConfig config, const std::string& bench_case, Clock* clock,
             std::ostream& out) {
  struct Case {
    const char* name;
    ImageStorage storage;
    bool jpeg_input;
    JpegColour colour;
  };
  const Case cases[] = {{"raw", ImageStorage::kRaw, false, JpegColour::kAloha},
                        {"jpeg", ImageStorage::kJpeg, false, JpegColour::kAloha},
                        {"mjpeg", ImageStorage::kJpeg, true, JpegColour::kAloha},
                        {"mjpeg-as-sent", ImageStorage::kJpeg, true, JpegColour::kStandard}};
  for (const Case& c : cases) {
    if (bench_case != "all" && bench_case != c.name) continue;
    config.storage = c.storage;
    config.jpeg_input = c.jpeg_input;
    config.jpeg_colour = c.colour;
    out << FormatBenchResult(config, RunRecorderBench(config, clock)) << std::flush;
  }
  return 0;
}

}  // namespace msact::recorder
