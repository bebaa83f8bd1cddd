// Standalone SVG plots for auditing by eye. segmentation_svg draws a hand's wrist speed u(t) and
// distance d(t) over time with one coloured band per segment, labelled with its phase: the paper's
// Fig. 1 for any stored take.
#ifndef MOTIONDB_PLOT_H_
#define MOTIONDB_PLOT_H_

#include <string>
#include <vector>

#include "motiondb/segmentation.h"

namespace motiondb {

// One <rect class="band" data-phase="P1" data-first="..." data-last="..."> per segment (its
// <title>, a browser's tooltip, gives phase and frames), a <text class="phase"> label above each
// band wide enough to hold it, one <polyline class="speed"> and one <polyline class="distance">.
// Opens in any browser.
std::string segmentation_svg(const WristSignals& signals, const std::vector<Segment>& segments,
                             double frame_time, const std::string& title);

}  // namespace motiondb

#endif  // MOTIONDB_PLOT_H_
