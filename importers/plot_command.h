// `motiondb plot segments --db FILE --take ID --hand left|right -o seg.svg`: the wrist speed and
// distance of one take with its phase bands (the paper's Fig. 1), as SVG.
#ifndef MOTIONDB_IMPORTERS_PLOT_COMMAND_H_
#define MOTIONDB_IMPORTERS_PLOT_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

int run_plot(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_IMPORTERS_PLOT_COMMAND_H_
