// `motiondb plot segments|fingers|hands`: option parsing around libmotiondb's plots (plot.h);
// each reads its input, makes one library call and writes the SVG atomically. cli/main.cc
// registers the command.
#ifndef MOTIONDB_EVAL_PLOT_COMMAND_H_
#define MOTIONDB_EVAL_PLOT_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

// `plot segments --db F --take ID [--hand right] -o seg.svg` (the sub-command word may stand
// anywhere, as before), `plot fingers ...`, `plot hands ...` (these two words first).
int run_plot(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_EVAL_PLOT_COMMAND_H_
