// Standalone SVG plots for auditing by eye, each one call from data to the document text (the
// caller writes it with write_file_atomically):
// - segmentation_svg: a hand's wrist speed u(t) and distance d(t) over time with one coloured
//   band per segment, labelled with its phase: the paper's Fig. 1 for any stored take.
// - finger_flexion_svg (plot_fingers.cc): the flexion of chosen finger joints over time, captured
//   against synthesized, over the captured body motion's segments and phases.
// - hands_svg (plot_hands.cc): both hands drawn from forward kinematics at chosen frames, front and
//   side view, fingers as polylines; several takes (captured, synthesized) side by side.
// Every element a test or a script needs carries a class and data- attributes (frames, phases,
// joint names); numbers in coordinates are for drawing only.
#ifndef MOTIONDB_PLOT_H_
#define MOTIONDB_PLOT_H_

#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/motion.h"
#include "motiondb/segmentation.h"

namespace motiondb {

// One <rect class="band" data-phase="P1" data-first="..." data-last="..."> per segment (its
// <title>, a browser's tooltip, gives phase and frames), a <text class="phase"> label above each
// band wide enough to hold it, one <polyline class="speed"> and one <polyline class="distance">.
// Opens in any browser.
std::string segmentation_svg(const WristSignals& signals, const std::vector<Segment>& segments,
                             double frame_time, const std::string& title);

// A take to plot: its motion and rig (both must outlive the call) and the name errors and labels
// use for it (normally the file's path).
struct PlotTake {
  const Motion* motion = nullptr;
  const HandRig* rig = nullptr;
  std::string name;
};

// Flexion of one joint in every frame, in degrees: the angle between the bone the joint turns
// (from the joint to its first child, a joint or an End Site) at rest and as posed, both in the
// parent joint's frame. It is how far the joint bends its bone about whatever axis the rig uses;
// twist about the bone itself does not count. A joint whose bone has no length (ZEGGS's
// zero-length tips) gives its whole rotation angle instead. `joint` must be a valid joint index.
std::vector<double> joint_flexion_deg(const Motion& motion, int joint);

struct FingerPlotOptions {
  // Joint names, looked up in the captured take first, then in the synthesized one; each must be
  // a finger joint of its rig. The other take's joint is the one of the same side, finger and
  // Phalanx (hand_rig.h). Empty: for each side with fingers (right first) the index and thumb
  // proximal joints (index first).
  std::vector<std::string> joints;
  // How the captured take's arms are cut into segments for the bands (segment_hand).
  SegmentationOptions segmentation;
};

// One <g class="panel" data-hand data-finger data-phalanx data-captured-joint
// data-synthesized-joint data-frames> per joint, holding one <rect class="band" data-hand
// data-phase data-first data-last> per five-phase segment of the captured take's arm on that side
// (none where it has no arm), a <polyline class="captured"> and a <polyline class="synthesized">
// of joint_flexion_deg (one point per frame; a take without the joint has no polyline and its
// data- attribute is "none") and a <text class="joint-label"> with the mean absolute difference.
// Fails with kInvalidInput, naming the take, when the two takes differ in frame count or frame
// time, a joint name is in neither skeleton or is no finger joint, or neither take has a finger
// joint to plot.
Result<std::string> finger_flexion_svg(const PlotTake& captured, const PlotTake& synthesized,
                                       const FingerPlotOptions& options = {});

// One row per frame, one column group per take (in order), and in each group a front and a side
// view of each hand: <g class="hand" data-take data-name data-frame data-view="front|side"
// data-hand="right|left" data-fingers> with a <line class="forearm">, one <polyline
// class="finger" data-finger data-joints> per finger chain (wrist, its joints, the End Site
// beyond the last), and a <circle class="wrist">. Views are in the body's frame of that frame (up
// = +Y, left = from the right shoulder to the left one made horizontal): the front view looks at
// the body from the front (the character's right hand on the left), the side view from its right
// side (forward to the right). Each hand is centred on its bounding box in the view; one scale
// (metres) for all cells, so hands of different takes compare. Fails with kInvalidInput, naming the
// take, for a frame outside a take, no frames, no takes, or a take with no arm on either side.
Result<std::string> hands_svg(const std::vector<PlotTake>& takes, const std::vector<int>& frames);

}  // namespace motiondb

#endif  // MOTIONDB_PLOT_H_
