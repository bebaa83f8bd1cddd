// The default gesture set. Each take is keyed in "right-arm space" (the chest frame, origin at the
// right shoulder joint's rest position, +X to the body's left, +Y up, +Z forward): a gesture is a
// list of arm poses (wrist target, elbow swivel, forearm twist, wrist flexion, clavicle shrug, hand
// shape) reached at phase boundaries, interpolated with minimum-jerk blends, so the wrist stops at
// every key as in real gesture phases. A two-bone IK turns each pose into joint rotations; the left
// arm is the mirror image of its own right-arm-space keys. This file makes one take (timing,
// noise, channels, phase labels) and writes the set; generator_gestures.cc keys the gestures and
// generator_arm.cc holds the skeleton and the IK (generator_internal.h).
#include "motiondb/eval/generator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <system_error>
#include <utility>

#include "generator_internal.h"
#include "motiondb/bvh.h"
#include "motiondb/file_io.h"

namespace motiondb {

namespace {

using namespace generator_internal;  // NOLINT(build/namespaces): the generator's own parts

// A smooth random signal: three sinusoids of random frequency in [f_lo, f_hi] Hz and phase whose
// amplitudes sum to `amplitude`.
struct Wobble {
  std::array<double, 3> amp{}, freq{}, phase{};

  static Wobble make(Rng& rng, double amplitude, double f_lo, double f_hi) {
    Wobble w;
    const double share[3] = {0.6, 0.3, 0.1};
    for (int i = 0; i < 3; ++i) {
      w.amp[i] = amplitude * share[i];
      w.freq[i] = rng.uniform(f_lo, f_hi);
      w.phase[i] = rng.uniform(0.0, 2 * kPi);
    }
    return w;
  }
  double at(double t) const {
    double sum = 0;
    for (int i = 0; i < 3; ++i) sum += amp[i] * std::sin(2 * kPi * freq[i] * t + phase[i]);
    return sum;
  }
};

// ---------------------------------------------------------------------------------------------
// One take.

struct ArmNoise {
  Wobble x, y, z, twist, flex;
  std::array<Wobble, kFingers> curl;
  Wobble spread;

  static ArmNoise make(Rng& rng, double scale) {
    ArmNoise n;
    n.x = Wobble::make(rng, 0.5 * scale, 0.15, 0.8);
    n.y = Wobble::make(rng, 0.5 * scale, 0.15, 0.8);
    n.z = Wobble::make(rng, 0.5 * scale, 0.15, 0.8);
    n.twist = Wobble::make(rng, 0.04 * scale, 0.15, 0.6);
    n.flex = Wobble::make(rng, 0.03 * scale, 0.15, 0.6);
    for (Wobble& w : n.curl) w = Wobble::make(rng, 0.025 * scale, 0.2, 0.8);
    n.spread = Wobble::make(rng, 0.015 * scale, 0.2, 0.8);
    return n;
  }
  ArmPose apply(ArmPose p, double t) const {
    p.wrist += Vector3d(x.at(t), y.at(t), z.at(t));
    p.twist += twist.at(t);
    p.flex += flex.at(t);
    for (int f = 0; f < kFingers; ++f)
      p.hand.curl[f] = std::clamp(p.hand.curl[f] + curl[f].at(t), -0.05, 1.05);
    p.hand.spread += spread.at(t);
    return p;
  }
};

struct BodyNoise {
  Wobble hips_x, hips_y, hips_z, yaw, spine_pitch, spine_roll, head_pitch, head_yaw;

  static BodyNoise make(Rng& rng, double scale) {
    BodyNoise n;
    n.hips_x = Wobble::make(rng, 1.0 * scale, 0.1, 0.4);
    n.hips_y = Wobble::make(rng, 0.3 * scale, 0.1, 0.4);
    n.hips_z = Wobble::make(rng, 0.6 * scale, 0.1, 0.4);
    n.yaw = Wobble::make(rng, radians(2) * scale, 0.05, 0.3);
    n.spine_pitch = Wobble::make(rng, radians(1.5) * scale, 0.1, 0.5);
    n.spine_roll = Wobble::make(rng, radians(1.0) * scale, 0.1, 0.5);
    n.head_pitch = Wobble::make(rng, radians(3) * scale, 0.2, 0.8);
    n.head_yaw = Wobble::make(rng, radians(4) * scale, 0.1, 0.5);
    return n;
  }
};

std::vector<Key> arm_keys(const GestureKeys& g, const TakeParams& p, const ArmPose& rest, Rng& rng,
                          std::array<double, 6>* boundaries) {
  std::vector<Key> keys;
  double t = 0;
  keys.push_back({t, rest});
  t += p.rest0;
  (*boundaries)[0] = t;
  keys.push_back({t, rest});
  t += p.preparation;
  (*boundaries)[1] = t;
  keys.push_back({t, g.preparation});
  for (const ArmPose& stroke : g.strokes) {
    t += p.beat;
    keys.push_back({t, stroke});
  }
  (*boundaries)[2] = t;
  ArmPose held = g.strokes.back();
  held.wrist += Vector3d(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
  t += p.hold;
  (*boundaries)[3] = t;
  keys.push_back({t, held});
  t += p.retraction;
  (*boundaries)[4] = t;
  keys.push_back({t, rest});
  t += p.rest1;
  (*boundaries)[5] = t;
  keys.push_back({t, rest});
  return keys;
}

TakeParams take_params(const GestureStyle& style, Rng& rng) {
  TakeParams p;
  p.amplitude = rng.uniform(0.75, 1.25);
  p.speed = rng.uniform(0.8, 1.25);
  p.offset = Vector3d(rng.uniform(-3, 3), rng.uniform(-5, 5), rng.uniform(-3, 3));
  p.repetitions = rng.between(style.min_reps, style.max_reps);
  p.rest0 = rng.uniform(0.4, 0.9);
  p.preparation = rng.uniform(0.4, 0.6) / p.speed;
  p.beat = style.beat * rng.uniform(0.9, 1.1) / p.speed;
  p.hold = rng.uniform(0.25, 0.6);
  p.retraction = rng.uniform(0.5, 0.7) / p.speed;
  p.rest1 = rng.uniform(0.4, 0.8);
  return p;
}

int stroke_keys(int gesture, const TakeParams& p) {
  switch (gesture) {
    case 0:
    case 3:
    case 5:
    case 6:
      return 2 * p.repetitions;
    case 7:
      return 2 * p.repetitions - 1;
    default:
      return 1;
  }
}

// Keeps every take within [3, 6] s: longer rests for short takes, faster phases for long ones.
void fit_duration(int gesture, TakeParams* p) {
  constexpr double kMin = 3.0, kMax = 6.0;
  const double total = p->rest0 + p->preparation + stroke_keys(gesture, *p) * p->beat + p->hold +
                       p->retraction + p->rest1;
  if (total < kMin) {
    p->rest0 += 0.5 * (kMin - total);
    p->rest1 += 0.5 * (kMin - total);
  } else if (total > kMax) {
    const double s = kMax / total;
    for (double* d : {&p->rest0, &p->preparation, &p->beat, &p->hold, &p->retraction, &p->rest1}) {
      *d *= s;
    }
  }
}

void set_rotation(const Joint& joint, const Quaterniond& q, Vector3d* previous, double* row) {
  const Vector3d angles = zyx_near(q, *previous);
  *previous = angles;
  const int c = joint.first_channel + static_cast<int>(joint.channels.size()) - 3;
  row[c] = angles[0];
  row[c + 1] = angles[1];
  row[c + 2] = angles[2];
}

// The keys of both arms: the active arm(s) key the gesture, an idle arm rests. `boundaries` are
// the phase boundaries (seconds) of the right arm of a two-handed take, else of the active arm.
struct ArmPlan {
  std::array<std::vector<Key>, 2> keys;
  std::array<ArmNoise, 2> noise;
  std::array<double, 2> lag = {0, 0};
  std::array<double, 6> boundaries{};
};

ArmPlan plan_arms(const GeneratorOptions& options, int gesture, const TakeParams& params, bool both,
                  bool right, Rng& rng) {
  ArmPlan plan;
  for (int side : {kRight, kLeft}) {
    Rng arm_rng = rng.fork();
    plan.noise[side] = ArmNoise::make(arm_rng, options.noise);
    const bool active = both || (side == kRight) == right;
    const ArmPose rest = rest_pose_of(jittered(relaxed_hand(), arm_rng));
    std::array<double, 6> b{};
    if (active) {
      const GestureKeys g = gesture_keys(gesture, params, arm_rng);
      plan.keys[side] = arm_keys(g, params, rest, arm_rng, &b);
      if (both && side == kLeft) plan.lag[side] = arm_rng.uniform(0.0, 0.06);
    } else {
      ArmPose idle = rest;
      idle.wrist +=
          Vector3d(arm_rng.uniform(-2, 2), arm_rng.uniform(-1, 1), arm_rng.uniform(-2, 2));
      plan.keys[side] = {{0.0, idle}};
    }
    if (active && (side == kRight || !both)) plan.boundaries = b;
  }
  return plan;
}

// Where the body stands and faces (random_placement) and how it sways.
struct BodyPlacement {
  double heading = 0;
  Vector3d origin = Vector3d::Zero();
  BodyNoise noise;
};

// The channels of one frame at time t: root, spine and head sway, both arms, standing legs.
// `previous` holds each joint's last Euler angles (continuity).
void pose_frame(const Body& body, const BodyPlacement& placement, const ArmPlan& arms, double t,
                std::vector<Vector3d>* previous, double* row) {
  const std::vector<Joint>& joints = body.skeleton.joints;
  const BodyNoise& n = placement.noise;
  const Quaterniond yaw = axis_angle(placement.heading + n.yaw.at(t), Vector3d::UnitY());
  const Vector3d hips(n.hips_x.at(t), kHipsHeight + n.hips_y.at(t), n.hips_z.at(t));
  const Vector3d root = placement.origin + yaw * hips;
  row[0] = root.x();
  row[1] = root.y();
  row[2] = root.z();
  set_rotation(joints[body.hips], yaw, &(*previous)[body.hips], row);
  const Quaterniond sway = axis_angle(n.spine_pitch.at(t) / 3, Vector3d::UnitX()) *
                           axis_angle(n.spine_roll.at(t) / 3, Vector3d::UnitZ());
  for (int j : {body.spine, body.spine1, body.spine2}) {
    set_rotation(joints[j], sway, &(*previous)[j], row);
  }
  const Quaterniond nod = axis_angle(n.head_yaw.at(t) / 2, Vector3d::UnitY()) *
                          axis_angle(n.head_pitch.at(t) / 2, Vector3d::UnitX());
  for (int j : {body.neck, body.head}) set_rotation(joints[j], nod, &(*previous)[j], row);

  for (int side : {kLeft, kRight}) {
    const ArmPose pose = arms.noise[side].apply(evaluate(arms.keys[side], t - arms.lag[side]), t);
    const ArmRotations r = solve_arm(pose);
    auto put = [&](int j, const Quaterniond& q) {
      set_rotation(joints[j], side == kLeft ? mirror(q) : q, &(*previous)[j], row);
    };
    const ArmJoints& arm = body.arms[side];
    put(arm.clavicle, r.clavicle);
    put(arm.upper, r.upper);
    put(arm.fore, r.fore);
    put(arm.hand, r.hand);
    for (int fi = 0; fi < kFingers; ++fi) {
      for (int k = 0; k < 3; ++k) put(arm.fingers[fi][k], r.fingers[fi][k]);
    }
    // Standing with soft knees; the sway of the hips is taken up in the legs.
    const double knee = radians(4) + 0.5 * n.hips_y.at(t) * radians(1);
    put(body.upleg[side], axis_angle(-knee, Vector3d::UnitX()));
    put(body.leg[side], axis_angle(2 * knee, Vector3d::UnitX()));
    put(body.foot[side], axis_angle(-knee, Vector3d::UnitX()));
    put(body.toe[side], Quaterniond::Identity());
  }
}

// The generator's phase labels of the frames: rest, preparation, stroke, hold, retraction, rest.
std::vector<GeneratedPhase> phase_labels(const std::array<double, 6>& boundaries, double fps,
                                         int frames) {
  std::vector<GeneratedPhase> phases;
  const char* const names[5] = {"rest", "preparation", "stroke", "hold", "retraction"};
  int first = 0;
  for (int i = 0; i < 6 && first < frames; ++i) {
    const int next =
        i == 5 ? frames
               : std::clamp(static_cast<int>(std::lround(boundaries[i] * fps)), first + 1, frames);
    phases.push_back({names[i == 5 ? 0 : i], first, next - 1});
    first = next;
  }
  return phases;
}

GeneratedTake make_take(const GeneratorOptions& options, int gesture, int variation) {
  const GestureStyle& style = styles()[gesture];
  Rng rng((static_cast<std::uint64_t>(options.seed) << 32) ^
          (static_cast<std::uint64_t>(gesture) << 20) ^ static_cast<std::uint64_t>(variation));
  rng.next();

  GeneratedTake take;
  take.gesture = style.name;
  take.variation = variation;
  take.name = take.gesture + "_v" + std::to_string(variation);

  TakeParams params = take_params(style, rng);
  fit_duration(gesture, &params);
  const bool both = rng.chance(style.two_handed);
  const bool right = rng.chance(0.6);
  take.hands = both ? "both" : (right ? "right" : "left");

  BodyPlacement placement;
  placement.heading = options.random_placement ? rng.uniform(-radians(30), radians(30)) : 0;
  placement.origin = options.random_placement
                         ? Vector3d(rng.uniform(-50, 50), 0, rng.uniform(-50, 50))
                         : Vector3d::Zero();
  placement.noise = BodyNoise::make(rng, options.noise);
  const ArmPlan arms = plan_arms(options, gesture, params, both, right, rng);

  const Body body = build_body();
  Motion& motion = take.motion;
  motion.skeleton = body.skeleton;
  motion.frame_time = 1.0 / options.fps;
  const double duration = arms.boundaries[5];
  const int frames = static_cast<int>(std::lround(duration * options.fps));
  motion.channels.setZero(frames, motion.skeleton.num_channels());
  std::vector<Vector3d> previous(motion.skeleton.joints.size(), Vector3d::Zero());
  for (int f = 0; f < frames; ++f) {
    pose_frame(body, placement, arms, f * motion.frame_time, &previous,
               motion.channels.row(f).data());
  }
  take.phases = phase_labels(arms.boundaries, options.fps, frames);
  return take;
}

}  // namespace

const std::vector<std::string>& gesture_types() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const GestureStyle& s : styles()) out.push_back(s.name);
    return out;
  }();
  return names;
}

Skeleton gesture_skeleton() { return build_body().skeleton; }

Status validate_generator_options(const GeneratorOptions& options) {
  auto bad = [](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, "generator options", what);
  };
  if (options.variations < 1 || options.variations > 1000) {
    return bad("variations must be in 1..1000, not " + std::to_string(options.variations));
  }
  if (!(options.fps >= 10 && options.fps <= 1000)) {
    return bad("fps must be in 10..1000, not " + std::to_string(options.fps));
  }
  if (!(options.noise >= 0 && options.noise <= 5)) {
    return bad("noise must be in 0..5, not " + std::to_string(options.noise));
  }
  return {};
}

Result<GeneratedTake> generate_take(const GeneratorOptions& options, int gesture, int variation) {
  MOTIONDB_TRY_STATUS(validate_generator_options(options));
  const int types = static_cast<int>(styles().size());
  if (gesture < 0 || gesture >= types) {
    return Error(
        ErrorCode::kInvalidInput, "generator",
        "gesture index " + std::to_string(gesture) + " is not in 0.." + std::to_string(types - 1));
  }
  if (variation < 1 || variation > 1000) {
    return Error(ErrorCode::kInvalidInput, "generator",
                 "variation " + std::to_string(variation) + " is not in 1..1000");
  }
  return make_take(options, gesture, variation);
}

std::vector<GeneratedTake> generate_gesture_set(const GeneratorOptions& options) {
  std::vector<GeneratedTake> takes;
  if (!validate_generator_options(options).ok()) return takes;
  for (int g = 0; g < static_cast<int>(styles().size()); ++g) {
    for (int v = 1; v <= options.variations; ++v) takes.push_back(make_take(options, g, v));
  }
  return takes;
}

Status write_gesture_set(const GeneratorOptions& options, const std::filesystem::path& dir) {
  MOTIONDB_TRY_STATUS(validate_generator_options(options));
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    return Error(ErrorCode::kIoError, dir.string(), "cannot create directory: " + ec.message());
  }
  std::ostringstream labels, phases;
  labels << "# motiondb default gesture set: seed " << options.seed << ", " << options.variations
         << " variations, " << options.fps << " fps\nfile,gesture\n";
  phases << "file,hands,phase,first_frame,last_frame\n";
  for (int g = 0; g < static_cast<int>(styles().size()); ++g) {
    for (int v = 1; v <= options.variations; ++v) {
      const GeneratedTake take = make_take(options, g, v);
      const std::string file = take.name + ".bvh";
      MOTIONDB_TRY_STATUS(save_bvh(take.motion, dir / file));
      labels << file << ',' << take.gesture << '\n';
      for (const GeneratedPhase& p : take.phases) {
        phases << file << ',' << take.hands << ',' << p.name << ',' << p.first_frame << ','
               << p.last_frame << '\n';
      }
    }
  }
  MOTIONDB_TRY_STATUS(write_file_atomically(dir / "phases.csv", phases.str()));
  return write_file_atomically(dir / "labels.csv", labels.str());
}

}  // namespace motiondb
