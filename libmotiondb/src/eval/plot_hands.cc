// `motiondb plot hands`: both hands from forward kinematics at chosen frames (plot.h). The view is
// built per frame from the shoulders rather than from the root's heading, because rigs disagree
// on which local axis of the root points forward (Bandai's bones all lie on X at rest); the line
// between the shoulders is where every rig agrees.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "motiondb/eval/plot.h"
#include "motiondb/kinematics.h"
#include "svg_writer.h"

namespace motiondb {

namespace {

constexpr double kCell = 110;    // px, one hand in one view
constexpr double kViewGap = 8;   // px between the front and the side view
constexpr double kTakeGap = 28;  // px between two takes' column groups
constexpr double kLeft = 84, kTop = 64, kRowGap = 18, kBottom = 12, kRight = 12;
constexpr double kMargin = 0.1;  // of a cell, kept free around the largest hand

const char* kFingerColours[kNumFingers] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b"};

Error invalid(const std::string& where, const std::string& what) {
  return Error(ErrorCode::kInvalidInput, where, what);
}

// The body's axes in one frame, world coordinates: up (+Y), left, forward = left x up.
struct BodyFrame {
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d left = Eigen::Vector3d::UnitX();
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();
};

BodyFrame body_frame(const PoseTrack& poses, const HandRig& rig, int frame) {
  BodyFrame body;
  const int l = rig.arm(Side::kLeft).shoulder, r = rig.arm(Side::kRight).shoulder;
  if (l >= 0 && r >= 0) {
    Eigen::Vector3d across = poses.position(frame, l) - poses.position(frame, r);
    across -= across.dot(body.up) * body.up;
    if (across.norm() > 1e-9) body.left = across.normalized();
  }
  body.forward = body.left.cross(body.up);
  return body;
}

// One hand as drawn: world points in metres, relative to the wrist.
struct HandShape {
  bool present = false;
  Eigen::Vector3d forearm = Eigen::Vector3d::Zero();  // wrist -> elbow direction (unit) or zero
  std::array<std::vector<Eigen::Vector3d>, kNumFingers> fingers;  // wrist, joints, End Site
  std::array<int, kNumFingers> joints{};                          // chain joints per finger
  int finger_count = 0;
};

HandShape hand_shape(const Skeleton& skeleton, const PoseTrack& poses, const ArmRig& arm,
                     int frame) {
  HandShape shape;
  if (arm.wrist < 0) return shape;
  shape.present = true;
  const double unit = skeleton.metres_per_unit;
  const Eigen::Vector3d wrist = poses.position(frame, arm.wrist);
  if (arm.elbow >= 0) {
    const Eigen::Vector3d to_elbow = poses.position(frame, arm.elbow) - wrist;
    if (to_elbow.norm() > 1e-12) shape.forearm = to_elbow.normalized();
  }
  for (int f = 0; f < kNumFingers; ++f) {
    const std::vector<int>& chain = arm.fingers[f];
    if (chain.empty()) continue;
    ++shape.finger_count;
    shape.joints[f] = static_cast<int>(chain.size());
    std::vector<Eigen::Vector3d>& points = shape.fingers[f];
    points.push_back(Eigen::Vector3d::Zero());
    for (int joint : chain) points.push_back(unit * (poses.position(frame, joint) - wrist));
    for (int child : skeleton.children(chain.back())) {
      if (skeleton.joints[child].end_site) {
        points.push_back(unit * (poses.position(frame, child) - wrist));
        break;
      }
    }
  }
  return shape;
}

// The 2-D bounding box of a hand in one view (metres, x across, y up): its centre and size.
struct ViewBox {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double size = 0;  // the larger side
};

Eigen::Vector3d view_axis(const BodyFrame& body, bool front) {
  return front ? body.left : body.forward;
}

ViewBox view_box(const HandShape& shape, const BodyFrame& body, bool front) {
  Eigen::Vector2d lo = Eigen::Vector2d::Zero(), hi = Eigen::Vector2d::Zero();  // the wrist
  for (const std::vector<Eigen::Vector3d>& points : shape.fingers) {
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector2d q(view_axis(body, front).dot(p), body.up.dot(p));
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
  }
  ViewBox box;
  box.centre = 0.5 * (lo + hi);
  box.size = (hi - lo).maxCoeff();
  return box;
}

Status check_input(const std::vector<PlotTake>& takes, const std::vector<int>& frames) {
  if (takes.empty()) return invalid("hands_svg", "no takes to draw");
  if (frames.empty()) return invalid(takes[0].name, "no frames to draw");
  for (const PlotTake& take : takes) {
    if (take.motion == nullptr || take.rig == nullptr) {
      return invalid(take.name, "hands_svg: no motion or rig");
    }
    if (take.rig->arm(Side::kLeft).wrist < 0 && take.rig->arm(Side::kRight).wrist < 0) {
      return invalid(take.name,
                     "no wrist found on either side (see --rig-overrides of motiondb "
                     "import for the joint roles)");
    }
    for (int frame : frames) {
      if (frame < 0 || frame >= take.motion->num_frames()) {
        return invalid(take.name, "frame " + std::to_string(frame) + " is outside the take (" +
                                      std::to_string(take.motion->num_frames()) + " frames, 0.." +
                                      std::to_string(take.motion->num_frames() - 1) + ")");
      }
    }
  }
  return {};
}

// Draws the hand with its bounding box's centre at (cx, cy); the wrist is where that puts it.
void write_hand(std::ostream& svg, const HandShape& shape, const BodyFrame& body, bool front,
                double cell_cx, double cell_cy, double scale) {
  const Eigen::Vector3d across = view_axis(body, front);
  const ViewBox box = view_box(shape, body, front);
  const double cx = cell_cx - scale * box.centre.x();
  const double cy = cell_cy + scale * box.centre.y();
  auto x_of = [&](const Eigen::Vector3d& p) { return svg_writer::px(cx + scale * across.dot(p)); };
  auto y_of = [&](const Eigen::Vector3d& p) { return svg_writer::px(cy - scale * body.up.dot(p)); };
  if (shape.forearm.norm() > 0) {
    const Eigen::Vector3d end = shape.forearm * (0.3 * kCell / scale);
    svg << "<line class=\"forearm\" x1=\"" << svg_writer::px(cx) << "\" y1=\"" << svg_writer::px(cy)
        << "\" x2=\"" << x_of(end) << "\" y2=\"" << y_of(end)
        << "\" stroke=\"#bbbbbb\" stroke-width=\"4\" stroke-linecap=\"round\"/>\n";
  }
  for (int f = 0; f < kNumFingers; ++f) {
    const std::vector<Eigen::Vector3d>& points = shape.fingers[f];
    if (points.empty()) continue;
    svg << "<polyline class=\"finger\" data-finger=\"" << finger_name(static_cast<Finger>(f))
        << "\" data-joints=\"" << shape.joints[f] << "\" fill=\"none\" stroke=\""
        << kFingerColours[f] << "\" stroke-width=\"1.6\" stroke-linejoin=\"round\" points=\"";
    for (const Eigen::Vector3d& p : points) svg << x_of(p) << ',' << y_of(p) << ' ';
    svg << "\"/>\n";
  }
  svg << "<circle class=\"wrist\" cx=\"" << svg_writer::px(cx) << "\" cy=\"" << svg_writer::px(cy)
      << "\" r=\"2.5\" fill=\"#333\"/>\n";
}

}  // namespace

Result<std::string> hands_svg(const std::vector<PlotTake>& takes, const std::vector<int>& frames) {
  MOTIONDB_TRY_STATUS(check_input(takes, frames));
  const size_t n_frames = frames.size();
  // Shapes and body frames of every take, frame and side; one scale for all of them.
  std::vector<HandShape> shapes;
  std::vector<BodyFrame> bodies;
  double extent = 0;
  for (const PlotTake& take : takes) {
    const PoseTrack poses = forward_kinematics(*take.motion);
    for (int frame : frames) {
      bodies.push_back(body_frame(poses, *take.rig, frame));
      for (Side side : {Side::kRight, Side::kLeft}) {
        shapes.push_back(hand_shape(take.motion->skeleton, poses, take.rig->arm(side), frame));
        for (bool front : {true, false}) {
          extent = std::max(extent, view_box(shapes.back(), bodies.back(), front).size);
        }
      }
    }
  }
  if (extent <= 0) extent = 0.2;  // no fingers anywhere: a 20 cm hand for the forearm stubs
  const double scale = (1 - 2 * kMargin) * kCell / extent;  // px per metre

  const double group_w = 4 * kCell + kViewGap;
  const double width =
      kLeft + static_cast<double>(takes.size()) * (group_w + kTakeGap) - kTakeGap + kRight;
  const double height =
      kTop + static_cast<double>(n_frames) * (kCell + kRowGap) - kRowGap + kBottom;
  std::ostringstream svg = svg_writer::document_stream();
  svg << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  svg_writer::open(svg, width, height, 11);
  std::string title = "hands:";
  for (size_t t = 0; t < takes.size(); ++t) title += (t ? " | " : " ") + takes[t].name;
  svg << "<title>" << svg_writer::escape(title) << "</title>\n";
  svg_writer::white_background(svg);
  svg << "<text x=\"8\" y=\"16\" font-size=\"13\">" << svg_writer::escape(title) << "</text>\n";
  char note[160];
  std::snprintf(note, sizeof(note), "cell %.1f cm, hand centred; dot: wrist; grey: to the elbow;",
                100 * kCell / scale);
  svg << "<text class=\"legend\" x=\"8\" y=\"30\" fill=\"#555\">" << note << ";";
  for (int f = 0; f < kNumFingers; ++f) {
    svg << " <tspan fill=\"" << kFingerColours[f] << "\">" << finger_name(static_cast<Finger>(f))
        << "</tspan>";
  }
  svg << "</text>\n";

  for (size_t t = 0; t < takes.size(); ++t) {
    const double x0 = kLeft + static_cast<double>(t) * (group_w + kTakeGap);
    svg << "<text class=\"take-label\" x=\"" << x0 << "\" y=\"" << kTop - 20 << "\">"
        << svg_writer::escape(takes[t].name) << "</text>\n";
    for (int v = 0; v < 2; ++v) {
      for (int s = 0; s < 2; ++s) {
        const double cx = x0 + v * (2 * kCell + kViewGap) + (s + 0.5) * kCell;
        svg << "<text class=\"view-label\" x=\"" << cx << "\" y=\"" << kTop - 6
            << "\" text-anchor=\"middle\" fill=\"#555\">" << (v == 0 ? "front" : "side") << ", "
            << (s == 0 ? "right" : "left") << "</text>\n";
      }
    }
  }
  for (size_t i = 0; i < n_frames; ++i) {
    const double y0 = kTop + static_cast<double>(i) * (kCell + kRowGap);
    char label[64];
    std::snprintf(label, sizeof(label), "frame %d", frames[i]);
    svg << "<text class=\"frame-label\" x=\"8\" y=\"" << y0 + kCell / 2 << "\">" << label
        << "</text>\n";
    for (size_t t = 0; t < takes.size(); ++t) {
      const double x0 = kLeft + static_cast<double>(t) * (group_w + kTakeGap);
      const BodyFrame& body = bodies[t * n_frames + i];
      for (int v = 0; v < 2; ++v) {
        for (int s = 0; s < 2; ++s) {
          const HandShape& shape = shapes[(t * n_frames + i) * 2 + static_cast<size_t>(s)];
          const double cell_x = x0 + v * (2 * kCell + kViewGap) + s * kCell;
          const size_t cell_id =
              ((t * n_frames + i) * 2 + static_cast<size_t>(v)) * 2 + static_cast<size_t>(s);
          svg << "<clipPath id=\"cell" << cell_id << "\"><rect x=\"" << cell_x << "\" y=\"" << y0
              << "\" width=\"" << kCell << "\" height=\"" << kCell << "\"/></clipPath>\n";
          svg << "<g class=\"hand\" data-take=\"" << t << "\" data-name=\""
              << svg_writer::escape(takes[t].name) << "\" data-frame=\"" << frames[i]
              << "\" data-view=\"" << (v == 0 ? "front" : "side") << "\" data-hand=\""
              << (s == 0 ? "right" : "left") << "\" data-fingers=\"" << shape.finger_count
              << "\" clip-path=\"url(#cell" << cell_id << ")\">\n";
          svg << "<rect class=\"cell\" x=\"" << cell_x << "\" y=\"" << y0 << "\" width=\"" << kCell
              << "\" height=\"" << kCell << "\" fill=\"#fafafa\" stroke=\"#ddd\"/>\n";
          if (shape.present) {
            write_hand(svg, shape, body, v == 0, cell_x + kCell / 2, y0 + kCell / 2, scale);
          }
          svg << "</g>\n";
        }
      }
    }
  }
  svg_writer::close(svg);
  return svg.str();
}

}  // namespace motiondb
