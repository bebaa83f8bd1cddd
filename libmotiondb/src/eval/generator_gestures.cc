// The default gesture set's gesture types as keyed arm poses (generator_internal.h): the hand
// shape of each type, the arm at rest, the keys of each type's preparation and stroke(s) with a
// little jitter, and the table of how often a type is two-handed, how often it repeats and how
// long a stroke key takes.
#include <algorithm>
#include <cmath>

#include "generator_internal.h"

namespace motiondb::generator_internal {

namespace {

HandShape gesture_hand(int gesture) {
  switch (gesture) {
    case 0:  // attention: index raised, the others curled, thumb over the middle finger
      return HandShape{{0.50, 0.00, 0.90, 0.95, 0.95}, 0.00, -0.10, 0.0, 0.7};
    case 1:  // big: spread fingers
      return HandShape{{0.00, 0.00, 0.02, 0.05, 0.05}, 0.35, 0.60};
    case 2:  // doubt-shrug: palms up, relaxed and a little open
      return HandShape{{0.15, 0.15, 0.20, 0.25, 0.30}, 0.15, 0.30};
    case 3:  // ok: thumb-index ring
      return HandShape{{0.40, 0.55, 0.15, 0.20, 0.25}, 0.12, 0.00, 1.0, 0.0};
    case 4:  // palm-presentation: open flat hand
      return HandShape{{0.05, 0.03, 0.03, 0.05, 0.08}, 0.10, 0.35};
    case 5:  // small: pinched fingers
      return HandShape{{0.40, 0.50, 0.55, 0.70, 0.80}, 0.00, 0.00, 0.6, 0.4};
    case 6:  // turn: relaxed curl
      return HandShape{{0.30, 0.35, 0.45, 0.50, 0.55}, 0.08, 0.10};
    default:  // wipe: flat hand, fingers together, thumb alongside
      return HandShape{{0.05, 0.02, 0.02, 0.02, 0.03}, -0.03, -0.40};
  }
}

ArmPose pose_at(const Vector3d& wrist, double twist, double flex, double swivel,
                const HandShape& hand) {
  ArmPose p;
  p.wrist = wrist;
  p.twist = twist;
  p.flex = flex;
  p.swivel = swivel;
  p.hand = hand;
  return p;
}

}  // namespace

HandShape mix(const HandShape& a, const HandShape& b, double w) {
  HandShape out;
  for (int f = 0; f < kFingers; ++f) out.curl[f] = a.curl[f] + w * (b.curl[f] - a.curl[f]);
  out.spread = a.spread + w * (b.spread - a.spread);
  out.thumb_abduct = a.thumb_abduct + w * (b.thumb_abduct - a.thumb_abduct);
  out.oppose_index = a.oppose_index + w * (b.oppose_index - a.oppose_index);
  out.oppose_middle = a.oppose_middle + w * (b.oppose_middle - a.oppose_middle);
  return out;
}

ArmPose mix(const ArmPose& a, const ArmPose& b, double w) {
  ArmPose out;
  out.wrist = a.wrist + w * (b.wrist - a.wrist);
  out.swivel = a.swivel + w * (b.swivel - a.swivel);
  out.twist = a.twist + w * (b.twist - a.twist);
  out.flex = a.flex + w * (b.flex - a.flex);
  out.deviation = a.deviation + w * (b.deviation - a.deviation);
  out.shrug = a.shrug + w * (b.shrug - a.shrug);
  out.hand = mix(a.hand, b.hand, w);
  return out;
}

ArmPose evaluate(const std::vector<Key>& keys, double t) {
  if (t <= keys.front().time) return keys.front().pose;
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    const Key& a = keys[i];
    const Key& b = keys[i + 1];
    if (t >= b.time) continue;
    const double span = b.time - a.time;
    const double u = span > 0 ? (t - a.time) / span : 1.0;
    const double w = u * u * u * (10 + u * (-15 + 6 * u));
    return mix(a.pose, b.pose, w);
  }
  return keys.back().pose;
}

// Hand shapes of the gesture types (curl: thumb, index, middle, ring, pinky).
HandShape relaxed_hand() { return HandShape{{0.30, 0.25, 0.32, 0.38, 0.45}, 0.05, 0.10}; }

ArmPose rest_pose_of(const HandShape& hand) {
  ArmPose rest;
  rest.wrist = Vector3d(-6, -49, 5);
  rest.twist = -0.1;
  rest.flex = 0.05;
  rest.hand = hand;
  return rest;
}

HandShape jittered(const HandShape& s, Rng& rng) {
  HandShape out = s;
  for (double& c : out.curl) c = std::clamp(c + rng.uniform(-0.06, 0.06), 0.0, 1.0);
  out.spread += rng.uniform(-0.04, 0.04);
  out.thumb_abduct += rng.uniform(-0.08, 0.08);
  return out;
}

// The gesture's keys. `rng` jitters positions and shapes a little (differs between two arms).
GestureKeys gesture_keys(int gesture, const TakeParams& p, Rng& rng) {
  const double a = p.amplitude;
  const Vector3d rest = rest_pose_of(relaxed_hand()).wrist;
  auto place = [&](const Vector3d& w) {
    const Vector3d jitter(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    return Vector3d(rest + (w - rest) * (1 + 0.5 * (a - 1)) + p.offset + jitter);
  };
  const HandShape hand = jittered(gesture_hand(gesture), rng);
  const HandShape relaxed = relaxed_hand();
  GestureKeys k;
  auto repeat = [&](const ArmPose& out) {
    for (int r = 0; r < p.repetitions; ++r) {
      k.strokes.push_back(out);
      k.strokes.push_back(k.preparation);
    }
  };
  switch (gesture) {
    case 0: {  // attention: hand raised in front, small forward beats
      k.preparation = pose_at(place({-14, -7, 28}), -0.6, -0.25, 0.3, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(0, 4, 5);
      out.flex = -0.35;
      repeat(out);
      break;
    }
    case 1: {  // big: hands sweep from the centre out wide
      k.preparation = pose_at(place({-10, -22, 30}), 0.3, 0.0, 0.1, mix(relaxed, hand, 0.4));
      ArmPose out = pose_at(Vector3d::Zero(), 0.8, -0.1, 0.5, hand);
      out.wrist = k.preparation.wrist + a * (place({-44, -5, 16}) - k.preparation.wrist);
      k.strokes.push_back(out);
      break;
    }
    case 2: {  // doubt-shrug: forearms out, palms up, shoulders raised
      k.preparation = pose_at(place({-20, -30, 16}), 1.4, -0.2, 0.2, mix(relaxed, hand, 0.6));
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(-10, 4, 3);
      out.shrug = 0.22 * a;
      out.twist = 1.6;
      out.flex = -0.3;
      out.hand = hand;
      k.strokes.push_back(out);
      break;
    }
    case 3: {  // ok: ring held in front of the chest, downward beats
      k.preparation = pose_at(place({-10, -20, 30}), -0.2, 0.1, 0.15, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(0, -6, 2);
      out.flex = 0.25;
      out.hand.curl[1] += 0.05;
      repeat(out);
      break;
    }
    case 4: {  // palm-presentation: the open hand moves forward and out, palm up
      k.preparation = pose_at(place({-14, -30, 22}), 0.9, 0.0, 0.1, mix(relaxed, hand, 0.5));
      ArmPose out = pose_at(k.preparation.wrist + a * Vector3d(-8, 4, 12), 1.45, -0.15, 0.1, hand);
      k.strokes.push_back(out);
      break;
    }
    case 5: {  // small: pinched fingers near the chest, tiny precise beats
      k.preparation = pose_at(place({-4, -18, 26}), -0.5, 0.2, 0.1, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(1.5, -2.5, 1.5);
      for (int f = 0; f < kFingers; ++f) out.hand.curl[f] = std::min(1.0, out.hand.curl[f] + 0.08);
      repeat(out);
      break;
    }
    case 6: {  // turn: the wrist rotates back and forth with a small circling path
      k.preparation = pose_at(place({-14, -24, 32}), -0.6, 0.0, 0.15, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(-4, 3, 2);
      out.twist = -0.6 + 1.5 * a;
      out.deviation = 0.15;
      repeat(out);
      break;
    }
    default: {  // wipe: flat hand, palm down, sweeping sideways
      k.preparation = pose_at(place({-2, -24, 34}), -1.45, 0.0, 0.3, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(-42, 2, -6);
      k.strokes.push_back(out);
      for (int r = 1; r < p.repetitions; ++r) {
        k.strokes.push_back(k.preparation);
        k.strokes.push_back(out);
      }
      break;
    }
  }
  return k;
}

const std::array<GestureStyle, 8>& styles() {
  static const std::array<GestureStyle, 8> table = {{
      {"attention", 0.0, 1, 2, 0.25},
      {"big", 0.75, 1, 1, 0.60},
      {"doubt-shrug", 1.0, 1, 1, 0.45},
      {"ok", 0.0, 2, 3, 0.22},
      {"palm-presentation", 0.35, 1, 1, 0.55},
      {"small", 0.0, 2, 4, 0.18},
      {"turn", 0.2, 2, 3, 0.40},
      {"wipe", 0.3, 1, 2, 0.45},
  }};
  return table;
}

}  // namespace motiondb::generator_internal
