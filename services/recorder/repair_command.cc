#include <cstdio>
#include <ostream>
#include <stdexcept>

#include "services/recorder/app.h"
#include "services/recorder/repair.h"

namespace msact::recorder {

int RunRepair(const RepairOptions& options, std::ostream& out) {
  if (!options.out.empty() && options.partials.size() != 1) {
    throw std::invalid_argument("--out needs exactly one partial file");
  }
  int failures = 0;
  for (const std::string& partial : options.partials) {
    try {
      const RepairResult result = RepairEpisode(partial, options.out);
      out << partial << " -> " << result.output_path << ": kept " << result.kept_ticks << " of "
          << result.flushed_ticks << " flushed ticks\n";
    } catch (const NothingToRepairError& error) {
      if (options.discard_empty && std::remove(partial.c_str()) == 0) {
        out << partial << ": held no complete tick; deleted\n";
        continue;
      }
      out << partial << ": " << error.what()
          << (options.discard_empty
                  ? ""
                  : "; `msact-recorder repair --discard-empty " + partial + "` deletes it")
          << "\n";
      ++failures;
    } catch (const RepairError& error) {
      out << partial << ": " << error.what() << "\n";
      ++failures;
    }
  }
  return failures > 0 ? 1 : 0;
}

}  // namespace msact::recorder
