// `motiondb plot fingers`: finger flexion over time, captured against synthesized (plot.h).
// Joints are paired between the two takes by side, finger and phalanx, the same pairing
// synthesis uses (finger_retarget.h), so a GENEA capture can be compared with a file whose
// fingers came from ZEGGS. The bands are the captured take's own five-phase segments: the query
// segments synthesis filled, as `motiondb query` cuts them.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "motiondb/eval/plot.h"
#include "motiondb/kinematics.h"
#include "svg_writer.h"

namespace motiondb {

namespace {

constexpr double kWidth = 1000, kLeft = 60, kRight = 20, kTop = 56, kPanelHeight = 130;
constexpr double kPanelGap = 34, kBottom = 36;
constexpr double kMinLabelledBandWidth = 18;  // px: "P1" at font-size 11 plus a margin
constexpr const char* kCapturedColour = "#222222";
constexpr const char* kSynthesizedColour = "#e6550d";

Error invalid(const std::string& where, const std::string& what) {
  return Error(ErrorCode::kInvalidInput, where, what);
}

// Where a finger joint sits in its rig.
struct FingerRole {
  Side side = Side::kRight;
  Finger finger = Finger::kIndex;
  Phalanx phalanx = Phalanx::kProximal;
};

std::optional<FingerRole> role_of(const Skeleton& skeleton, const HandRig& rig, int joint) {
  for (int s = 0; s < 2; ++s) {
    for (int f = 0; f < kNumFingers; ++f) {
      const std::vector<int>& chain = rig.arms[s].fingers[f];
      const std::vector<Phalanx> roles =
          finger_phalanges(skeleton, rig.arms[s], static_cast<Finger>(f));
      for (size_t k = 0; k < chain.size(); ++k) {
        if (chain[k] == joint) {
          return FingerRole{static_cast<Side>(s), static_cast<Finger>(f), roles[k]};
        }
      }
    }
  }
  return std::nullopt;
}

struct PanelJoints {
  FingerRole role;
  int captured = -1;  // joint index in each take, or -1
  int synthesized = -1;
};

int joint_with_role(const PlotTake& take, const FingerRole& role) {
  return finger_joint(take.motion->skeleton, take.rig->arm(role.side), role.finger, role.phalanx);
}

Result<PanelJoints> named_joint(const PlotTake& captured, const PlotTake& synthesized,
                                const std::string& name) {
  for (const PlotTake* take : {&captured, &synthesized}) {
    const int joint = take->motion->skeleton.find(name);
    if (joint < 0) continue;
    const std::optional<FingerRole> role = role_of(take->motion->skeleton, *take->rig, joint);
    if (!role) {
      const std::string rig_role = take->rig->role(joint);
      return invalid(take->name, "joint '" + name + "' is not a finger joint (its rig role is " +
                                     (rig_role.empty() ? std::string("none") : rig_role) + ")");
    }
    PanelJoints panel;
    panel.role = *role;
    panel.captured = take == &captured ? joint : joint_with_role(captured, *role);
    panel.synthesized = take == &synthesized ? joint : joint_with_role(synthesized, *role);
    return panel;
  }
  return invalid(captured.name, "no joint named '" + name + "' here or in " + synthesized.name);
}

// Per side with fingers (right first), index then thumb proximal, from whichever take has them.
std::vector<PanelJoints> default_joints(const PlotTake& captured, const PlotTake& synthesized) {
  std::vector<PanelJoints> panels;
  for (Side side : {Side::kRight, Side::kLeft}) {
    for (Finger finger : {Finger::kIndex, Finger::kThumb}) {
      PanelJoints panel;
      panel.role = FingerRole{side, finger, Phalanx::kProximal};
      panel.captured = joint_with_role(captured, panel.role);
      panel.synthesized = joint_with_role(synthesized, panel.role);
      if (panel.captured >= 0 || panel.synthesized >= 0) panels.push_back(panel);
    }
  }
  return panels;
}

Status check_takes(const PlotTake& captured, const PlotTake& synthesized) {
  for (const PlotTake* take : {&captured, &synthesized}) {
    if (take->motion == nullptr || take->rig == nullptr) {
      return invalid(take->name, "finger_flexion_svg: no motion or rig");
    }
    if (take->motion->num_frames() == 0) return invalid(take->name, "the take has no frames");
  }
  const Motion& a = *captured.motion;
  const Motion& b = *synthesized.motion;
  if (a.num_frames() != b.num_frames() ||
      std::abs(a.frame_time - b.frame_time) > 1e-6 * a.frame_time) {
    char what[256];
    std::snprintf(what, sizeof(what),
                  "has %d frames at %.6g s, but %s has %d frames at %.6g s: a finger plot "
                  "compares the same frames",
                  b.num_frames(), b.frame_time, captured.name.c_str(), a.num_frames(),
                  a.frame_time);
    return invalid(synthesized.name, what);
  }
  return {};
}

// The five-phase segments of the captured take's arm on each side (empty without an arm).
Result<std::array<std::vector<Segment>, 2>> captured_segments(const PlotTake& captured,
                                                              const SegmentationOptions& options) {
  std::array<std::vector<Segment>, 2> out;
  const PoseTrack poses = root_relative(forward_kinematics(*captured.motion));
  for (int s = 0; s < 2; ++s) {
    if (!captured.rig->arms[s].has_arm()) continue;
    Result<HandTrack> track =
        extract_hand_track(*captured.motion, poses, *captured.rig, static_cast<Side>(s));
    if (!track.ok()) return Error(track.error().code(), captured.name, track.error().what());
    Result<std::vector<Segment>> segments = segment_hand(track.value(), options);
    if (!segments.ok()) {
      return Error(segments.error().code(), captured.name, segments.error().what());
    }
    out[s] = std::move(segments).value();
  }
  return out;
}

std::string joint_name(const PlotTake& take, int joint) {
  return joint < 0 ? std::string("none") : take.motion->skeleton.joints[joint].name;
}

struct Panel {
  PanelJoints joints;
  std::vector<double> captured, synthesized;  // degrees per frame (empty: no joint)
};

void write_panel(std::ostream& svg, const Panel& panel, const PlotTake& captured,
                 const PlotTake& synthesized, const std::vector<Segment>& segments, double top,
                 int frames) {
  const double plot_w = kWidth - kLeft - kRight;
  double max_deg = 10;
  for (const std::vector<double>* curve : {&panel.captured, &panel.synthesized}) {
    for (double v : *curve) max_deg = std::max(max_deg, v);
  }
  max_deg = 10 * std::ceil(max_deg / 10);
  auto x_of = [&](double frame) { return kLeft + plot_w * frame / std::max(1, frames - 1); };
  auto y_of = [&](double deg) { return top + kPanelHeight * (1.0 - deg / max_deg); };
  const FingerRole& role = panel.joints.role;
  svg << "<g class=\"panel\" data-hand=\"" << side_name(role.side) << "\" data-finger=\""
      << finger_name(role.finger) << "\" data-phalanx=\"" << phalanx_name(role.phalanx)
      << "\" data-captured-joint=\""
      << svg_writer::escape(joint_name(captured, panel.joints.captured))
      << "\" data-synthesized-joint=\""
      << svg_writer::escape(joint_name(synthesized, panel.joints.synthesized))
      << "\" data-frames=\"" << frames << "\">\n";
  for (const Segment& s : segments) {
    const double x0 = x_of(s.first_frame);
    const double x1 = x_of(std::min(s.last_frame + 1, frames - 1));
    svg << "<rect class=\"band\" data-hand=\"" << side_name(s.hand) << "\" data-phase=\""
        << phase_name(s.phase) << "\" data-first=\"" << s.first_frame << "\" data-last=\""
        << s.last_frame << "\" x=\"" << svg_writer::px(x0) << "\" y=\"" << top << "\" width=\""
        << std::max(0.5, svg_writer::px(x1 - x0)) << "\" height=\"" << kPanelHeight << "\" fill=\""
        << svg_writer::phase_colour(s.phase) << "\"><title>" << phase_name(s.phase) << " frames "
        << s.first_frame << "-" << s.last_frame << "</title></rect>\n";
    if (x1 - x0 >= kMinLabelledBandWidth) {
      svg << "<text class=\"phase\" x=\"" << svg_writer::px((x0 + x1) / 2) << "\" y=\"" << top + 11
          << "\" text-anchor=\"middle\" fill=\"#777\">" << phase_name(s.phase) << "</text>\n";
    }
  }
  auto polyline = [&](const std::vector<double>& values, const char* cls, const char* colour,
                      const std::string& joint) {
    if (values.empty()) return;
    svg << "<polyline class=\"" << cls << "\" data-joint=\"" << svg_writer::escape(joint)
        << "\" fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1.3\" points=\"";
    for (size_t t = 0; t < values.size(); ++t) {
      svg << svg_writer::px(x_of(static_cast<double>(t))) << ',' << svg_writer::px(y_of(values[t]))
          << ' ';
    }
    svg << "\"/>\n";
  };
  polyline(panel.captured, "captured", kCapturedColour,
           joint_name(captured, panel.joints.captured));
  polyline(panel.synthesized, "synthesized", kSynthesizedColour,
           joint_name(synthesized, panel.joints.synthesized));
  // Frame and y ticks.
  svg << "<rect class=\"frame\" x=\"" << kLeft << "\" y=\"" << top << "\" width=\"" << plot_w
      << "\" height=\"" << kPanelHeight << "\" fill=\"none\" stroke=\"#888\"/>\n";
  for (double deg : {0.0, max_deg / 2, max_deg}) {
    svg << "<text x=\"" << kLeft - 4 << "\" y=\"" << y_of(deg) + 4 << "\" text-anchor=\"end\">"
        << deg << "°</text>\n";
  }
  std::string label = std::string(side_name(role.side)) + " " + finger_name(role.finger) + " " +
                      phalanx_name(role.phalanx) + ": " +
                      joint_name(captured, panel.joints.captured) + " (captured), " +
                      joint_name(synthesized, panel.joints.synthesized) + " (synthesized)";
  if (!panel.captured.empty() && !panel.synthesized.empty()) {
    double sum = 0;
    for (size_t t = 0; t < panel.captured.size(); ++t) {
      sum += std::abs(panel.captured[t] - panel.synthesized[t]);
    }
    char diff[64];
    std::snprintf(diff, sizeof(diff), "; mean |difference| %.1f°",
                  sum / static_cast<double>(panel.captured.size()));
    label += diff;
  }
  svg << "<text class=\"joint-label\" x=\"" << kLeft << "\" y=\"" << top - 5 << "\">"
      << svg_writer::escape(label) << "</text>\n";
  svg << "</g>\n";
}

}  // namespace

std::vector<double> joint_flexion_deg(const Motion& motion, int joint) {
  const Skeleton& skeleton = motion.skeleton;
  const Joint& j = skeleton.joints[joint];
  const std::vector<int> children = skeleton.children(joint);
  const Eigen::Vector3d bone =
      children.empty() ? Eigen::Vector3d::Zero() : skeleton.joints[children[0]].offset;
  const bool has_bone = bone.norm() > 1e-9 * std::max(1.0, j.offset.norm());
  std::vector<double> out(static_cast<size_t>(motion.num_frames()));
  for (int f = 0; f < motion.num_frames(); ++f) {
    const Eigen::Quaterniond q = joint_rotation(j, motion.channels.row(f).data());
    double angle;
    if (has_bone) {
      const Eigen::Vector3d posed = q * bone;
      angle = std::atan2(bone.cross(posed).norm(), bone.dot(posed));
    } else {
      angle = rotation_angle(q, Eigen::Quaterniond::Identity());
    }
    out[static_cast<size_t>(f)] = angle * 180.0 / M_PI;
  }
  return out;
}

Result<std::string> finger_flexion_svg(const PlotTake& captured, const PlotTake& synthesized,
                                       const FingerPlotOptions& options) {
  MOTIONDB_TRY_STATUS(check_takes(captured, synthesized));
  std::vector<PanelJoints> chosen;
  for (const std::string& name : options.joints) {
    MOTIONDB_TRY(PanelJoints panel, named_joint(captured, synthesized, name));
    chosen.push_back(panel);
  }
  if (options.joints.empty()) chosen = default_joints(captured, synthesized);
  if (chosen.empty()) {
    return invalid(captured.name,
                   "neither it nor " + synthesized.name + " has finger joints to plot");
  }
  MOTIONDB_TRY(const auto segments, captured_segments(captured, options.segmentation));

  const int frames = captured.motion->num_frames();
  const double height = kTop + 12 +
                        static_cast<double>(chosen.size()) * (kPanelHeight + kPanelGap) -
                        kPanelGap + kBottom;
  std::ostringstream svg = svg_writer::document_stream();
  svg << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  svg_writer::open(svg, kWidth, height, 11);
  const std::string title =
      "finger flexion: " + captured.name + " (captured) vs " + synthesized.name + " (synthesized)";
  svg << "<title>" << svg_writer::escape(title) << "</title>\n";
  svg_writer::white_background(svg);
  svg << "<text x=\"" << kLeft << "\" y=\"18\" font-size=\"13\">" << svg_writer::escape(title)
      << "</text>\n";
  svg << "<text class=\"legend\" x=\"" << kLeft << "\" y=\"34\"><tspan fill=\"" << kCapturedColour
      << "\">— captured</tspan>  <tspan fill=\"" << kSynthesizedColour
      << "\">— synthesized</tspan>  <tspan fill=\"#777\">bands: the captured arm's segments "
         "(P1..P5); flexion = bend of the joint's bone from rest, degrees</tspan></text>\n";
  for (size_t i = 0; i < chosen.size(); ++i) {
    Panel panel;
    panel.joints = chosen[i];
    if (panel.joints.captured >= 0) {
      panel.captured = joint_flexion_deg(*captured.motion, panel.joints.captured);
    }
    if (panel.joints.synthesized >= 0) {
      panel.synthesized = joint_flexion_deg(*synthesized.motion, panel.joints.synthesized);
    }
    const double top = kTop + static_cast<double>(i) * (kPanelHeight + kPanelGap) + 12;
    write_panel(svg, panel, captured, synthesized,
                segments[static_cast<int>(panel.joints.role.side)], top, frames);
  }
  const double axis_y = height - kBottom + 18;
  const double seconds = std::max(0, frames - 1) * captured.motion->frame_time;
  for (int i = 0; i <= 5; ++i) {
    char label[32];
    std::snprintf(label, sizeof(label), "%.2f s", seconds * i / 5.0);
    svg << "<text x=\"" << kLeft + (kWidth - kLeft - kRight) * i / 5.0 << "\" y=\"" << axis_y
        << "\" text-anchor=\"middle\">" << label << "</text>\n";
  }
  svg_writer::close(svg);
  return svg.str();
}

}  // namespace motiondb
