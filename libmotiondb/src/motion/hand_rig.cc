// Hand rig rules. Names are cut into lower-case tokens (see tokenize()); a joint is classified by
// its tokens (side, upper arm / forearm / hand / finger word, or "excluded" for helper, twist,
// roll, end and tip joints), and structure ties the classes together per side:
//   elbow    = the first forearm-class joint of that side (RightForeArm, b_r_forearm, rradius,
//              LowerArm_R, ElbowRight)
//   shoulder = the elbow's nearest upper-arm-class ancestor (RightArm, b_r_arm, rhumerus,
//              UpperArm_R), else its nearest "shoulder" ancestor (ShoulderRight)
//   wrist    = the first hand/wrist-class joint below the elbow (RightHand, b_r_wrist, rwrist,
//              Hand_R)
//   fingers  = finger-class joints below the wrist, one chain per finger word, each joint below
//              the previous one (so RightInHandIndex > RightHandIndex1.. and b_l_thumb0..3)
// Rules never look at a joint an override names; arm overrides are applied before the finger
// rules run, so an overridden wrist still gets its fingers found.
#include "motiondb/hand_rig.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>

namespace motiondb {

const char* side_name(Side side) { return side == Side::kLeft ? "left" : "right"; }

const char* finger_name(Finger finger) {
  switch (finger) {
    case Finger::kThumb:
      return "thumb";
    case Finger::kIndex:
      return "index";
    case Finger::kMiddle:
      return "middle";
    case Finger::kRing:
      return "ring";
    case Finger::kPinky:
      return "pinky";
  }
  return "?";
}

bool ArmRig::has_fingers() const {
  for (const std::vector<int>& chain : fingers) {
    if (!chain.empty()) return true;
  }
  return false;
}

std::vector<int> ArmRig::finger_joints() const {
  std::vector<int> out;
  for (const std::vector<int>& chain : fingers) out.insert(out.end(), chain.begin(), chain.end());
  return out;
}

std::string HandRig::role(int joint) const {
  if (joint < 0) return "";
  if (joint == root) return "root";
  for (int s = 0; s < 2; ++s) {
    const ArmRig& rig = arms[s];
    const std::string side = side_name(static_cast<Side>(s));
    if (joint == rig.shoulder) return side + ".shoulder";
    if (joint == rig.elbow) return side + ".elbow";
    if (joint == rig.wrist) return side + ".wrist";
    for (int f = 0; f < kNumFingers; ++f) {
      const std::vector<int>& chain = rig.fingers[f];
      for (size_t k = 0; k < chain.size(); ++k) {
        if (chain[k] == joint) {
          return side + "." + finger_name(static_cast<Finger>(f)) + "." + std::to_string(k + 1);
        }
      }
    }
  }
  return "";
}

namespace {

// ---------------------------------------------------------------------------------------------
// Roles as text ("right.index.2") and back.

constexpr int kMaxChainPosition = 16;

enum class RoleKind { kNone, kRoot, kShoulder, kElbow, kWrist, kFinger };

struct RoleRef {
  RoleKind kind = RoleKind::kNone;
  int side = 0;      // Side as int
  int finger = 0;    // Finger as int
  int position = 0;  // 1-based place in the finger chain
};

std::optional<RoleRef> parse_role(std::string_view text) {
  RoleRef role;
  if (text == "none") return role;
  if (text == "root") {
    role.kind = RoleKind::kRoot;
    return role;
  }
  const size_t dot = text.find('.');
  if (dot == std::string_view::npos) return std::nullopt;
  const std::string_view side = text.substr(0, dot);
  if (side == "left") {
    role.side = static_cast<int>(Side::kLeft);
  } else if (side == "right") {
    role.side = static_cast<int>(Side::kRight);
  } else {
    return std::nullopt;
  }
  const std::string_view rest = text.substr(dot + 1);
  if (rest == "shoulder") role.kind = RoleKind::kShoulder;
  if (rest == "elbow") role.kind = RoleKind::kElbow;
  if (rest == "wrist") role.kind = RoleKind::kWrist;
  if (role.kind != RoleKind::kNone) return role;

  const size_t dot2 = rest.find('.');
  if (dot2 == std::string_view::npos) return std::nullopt;
  const std::string_view finger = rest.substr(0, dot2);
  const std::string_view number = rest.substr(dot2 + 1);
  role.finger = -1;
  for (int f = 0; f < kNumFingers; ++f) {
    if (finger == finger_name(static_cast<Finger>(f))) role.finger = f;
  }
  if (role.finger < 0 || number.empty() || number.size() > 2) return std::nullopt;
  int position = 0;
  for (char c : number) {
    if (c < '0' || c > '9') return std::nullopt;
    position = position * 10 + (c - '0');
  }
  if (position < 1 || position > kMaxChainPosition) return std::nullopt;
  role.kind = RoleKind::kFinger;
  role.position = position;
  return role;
}

std::string unknown_role_message(std::string_view role) {
  return "unknown rig role '" + std::string(role) +
         "' (expected root, none, left|right.shoulder|elbow|wrist or "
         "left|right.thumb|index|middle|ring|pinky.N with N in 1.." +
         std::to_string(kMaxChainPosition) + ")";
}

// ---------------------------------------------------------------------------------------------
// Joint names as tokens.
//
// A name is cut at a namespace colon (`mixamorig:RightHand` -> `RightHand`), at every
// non-alphanumeric character, at lower->upper case changes, at the end of a run of capitals
// followed by a lower-case letter (`RThumb` -> R, Thumb) and between letters and digits; tokens are
// lower-cased. A side letter glued to a known word is split off (CMU `rhumerus` -> r, humerus), and
// compounds are merged (`Fore Arm`, `Lower Arm` -> forearm; `Upper Arm`, `Up Arm` -> upperarm).

bool is_lower(char c) { return std::islower(static_cast<unsigned char>(c)) != 0; }
bool is_upper(char c) { return std::isupper(static_cast<unsigned char>(c)) != 0; }
bool is_digit(char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; }
bool is_alnum(char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; }

const std::set<std::string>& glue_words() {
  static const std::set<std::string> words = {
      "humerus", "radius", "ulna",  "wrist",    "hand",     "fingers",  "finger",   "thumb",
      "index",   "middle", "ring",  "pinky",    "palm",     "clavicle", "shoulder", "elbow",
      "forearm", "arm",    "uparm", "upperarm", "lowerarm", "collar"};
  return words;
}

std::vector<std::string> split_glued_side(const std::string& token) {
  const std::set<std::string>& known = glue_words();
  for (const char* side : {"right", "left", "r", "l"}) {
    const std::string s = side;
    if (token.size() > s.size() + 2 && token.compare(0, s.size(), s) == 0 &&
        known.count(token.substr(s.size())) != 0) {
      return {s, token.substr(s.size())};
    }
    if (s.size() > 1 && token.size() > s.size() + 2 &&
        token.compare(token.size() - s.size(), s.size(), s) == 0 &&
        known.count(token.substr(0, token.size() - s.size())) != 0) {
      return {token.substr(0, token.size() - s.size()), s};
    }
  }
  return {token};
}

std::vector<std::string> tokenize(std::string_view name) {
  const size_t colon = name.rfind(':');
  if (colon != std::string_view::npos) name = name.substr(colon + 1);

  std::vector<std::string> raw;
  std::string current;
  auto flush = [&]() {
    if (!current.empty()) raw.push_back(current);
    current.clear();
  };
  for (size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    if (!is_alnum(c)) {
      flush();
      continue;
    }
    if (!current.empty()) {
      const char p = name[i - 1];
      const bool case_step = is_lower(p) && is_upper(c);
      const bool acronym_end =
          is_upper(p) && is_upper(c) && i + 1 < name.size() && is_lower(name[i + 1]);
      const bool digit_step = is_digit(p) != is_digit(c);
      if (case_step || acronym_end || digit_step) flush();
    }
    current += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  flush();

  std::vector<std::string> split;
  for (const std::string& token : raw) {
    for (std::string& part : split_glued_side(token)) split.push_back(std::move(part));
  }

  std::vector<std::string> tokens;
  for (size_t i = 0; i < split.size(); ++i) {
    const std::string& t = split[i];
    const bool next_is_arm = i + 1 < split.size() && split[i + 1] == "arm";
    if (next_is_arm && (t == "fore" || t == "lower" || t == "low")) {
      tokens.push_back("forearm");
      ++i;
    } else if (next_is_arm && (t == "upper" || t == "up")) {
      tokens.push_back("upperarm");
      ++i;
    } else if (t == "lowerarm") {
      tokens.push_back("forearm");
    } else if (t == "uparm") {
      tokens.push_back("upperarm");
    } else {
      tokens.push_back(t);
    }
  }
  return tokens;
}

// What a joint name says about the joint.
enum class Part { kOther, kHips, kShoulderWord, kUpperArm, kForeArm, kHand, kMitten, kFinger };

struct NameInfo {
  int side = -1;          // -1 unknown, else Side as int
  bool excluded = false;  // a helper, twist, roll or end joint: never takes a role by rule
  Part part = Part::kOther;
  int finger = -1;  // Finger as int when part == kFinger
};

int finger_word(const std::string& token) {
  if (token == "thumb") return static_cast<int>(Finger::kThumb);
  if (token == "index" || token == "pointer") return static_cast<int>(Finger::kIndex);
  if (token == "middle" || token == "mid") return static_cast<int>(Finger::kMiddle);
  if (token == "ring") return static_cast<int>(Finger::kRing);
  if (token == "pinky" || token == "pinkie" || token == "little") {
    return static_cast<int>(Finger::kPinky);
  }
  return -1;
}

NameInfo classify(std::string_view name) {
  static const std::set<std::string> kExcluding = {
      "end",    "twist", "roll", "nub",  "null", "tip", "helper", "ik",       "pole",
      "target", "share", "scap", "delt", "bend", "aux", "dummy",  "effector", "site"};
  const std::vector<std::string> tokens = tokenize(name);
  NameInfo info;
  bool hand = false, forearm = false, upperarm = false, shoulder = false, hips = false;
  bool mitten = false;
  for (size_t i = 0; i < tokens.size(); ++i) {
    const std::string& t = tokens[i];
    if (t == "r" || t == "right" || t == "rt") {
      if (info.side < 0) info.side = static_cast<int>(Side::kRight);
    } else if (t == "l" || t == "left" || t == "lt") {
      if (info.side < 0) info.side = static_cast<int>(Side::kLeft);
    } else if (kExcluding.count(t) != 0) {
      info.excluded = true;
    } else if (i == 0 && t == "p" && tokens.size() > 1) {
      info.excluded = true;  // GENEA/TWH marks helper joints with a `p_` prefix
    } else if (finger_word(t) >= 0) {
      if (info.finger < 0) info.finger = finger_word(t);
    } else if (t == "finger" || t == "fingers") {
      // 3ds Max Biped numbers fingers: Finger0 = thumb ... Finger4 = pinky, Finger01 = its 2nd
      // segment. Any other `finger(s)` names the four fingers as one (CMU `rfingers`).
      const bool numbered =
          i + 1 < tokens.size() && is_digit(tokens[i + 1][0]) && tokens[i + 1][0] <= '4';
      if (numbered && info.finger < 0) {
        info.finger = tokens[i + 1][0] - '0';
      } else if (!numbered) {
        mitten = true;
      }
    } else if (t == "hand" || t == "wrist" || t == "palm") {
      hand = true;
    } else if (t == "forearm" || t == "radius" || t == "ulna" || t == "elbow") {
      forearm = true;
    } else if (t == "upperarm" || t == "humerus" || t == "arm") {
      upperarm = true;
    } else if (t == "shoulder") {
      shoulder = true;
    } else if (t == "hips" || t == "pelvis" || t == "hip") {
      hips = true;
    }
  }
  if (info.finger >= 0) {
    info.part = Part::kFinger;
  } else if (mitten) {
    info.part = Part::kMitten;
  } else if (hand) {
    info.part = Part::kHand;
  } else if (forearm) {
    info.part = Part::kForeArm;
  } else if (upperarm) {
    info.part = Part::kUpperArm;
  } else if (shoulder) {
    info.part = Part::kShoulderWord;
  } else if (hips && info.side < 0) {
    info.part = Part::kHips;
  }
  return info;
}

// ---------------------------------------------------------------------------------------------
// Rules.

struct RuleContext {
  const Skeleton& skeleton;
  std::vector<NameInfo> info;
  std::vector<bool> blocked;  // named by an override, or an End Site: no rule assigns it

  bool eligible(int j) const { return !blocked[j] && !info[j].excluded; }
  bool on_side(int j, int side) const { return info[j].side < 0 || info[j].side == side; }
  bool is_descendant(int j, int ancestor) const {
    while (j > ancestor) j = skeleton.joints[j].parent;
    return j == ancestor;
  }
};

int find_elbow(const RuleContext& ctx, int side) {
  for (int j = 0; j < ctx.skeleton.num_joints(); ++j) {
    if (ctx.eligible(j) && ctx.info[j].side == side && ctx.info[j].part == Part::kForeArm) return j;
  }
  return -1;
}

int find_shoulder(const RuleContext& ctx, int side, int elbow) {
  // The nearest upper-arm ancestor (RightArm, b_r_arm, rhumerus, UpperArm_R); skeletons that call
  // the upper-arm joint "shoulder" (ShoulderRight > ElbowRight) have none, so fall back to that.
  for (Part wanted : {Part::kUpperArm, Part::kShoulderWord}) {
    for (int j = ctx.skeleton.joints[elbow].parent; j >= 0; j = ctx.skeleton.joints[j].parent) {
      if (ctx.eligible(j) && ctx.on_side(j, side) && ctx.info[j].part == wanted) return j;
    }
  }
  return -1;
}

// The first hand or wrist joint below `below` (the elbow; or the root when no elbow was found).
// CMU's chain rradius > rwrist > rhand gives rwrist. An ASF joint sits at the start of its bone, so
// rwrist sits at the end of the radius bone, which is the anatomical wrist. On subject 02, elbow to
// rwrist is 0.67 of shoulder to elbow, and rwrist to the finger tips is 0.60 of it. The adult
// ratios are about 0.8 and 0.6. With rhand as the wrist they would be 1.0 and 0.26, a 7 cm hand.
// So the rwrist bone (dof ry, the twist) is the carpal/metacarpal part of the hand, and rhand
// (rx rz) with rfingers are the four-finger "mitten" (see find_fingers). The thumb branches off
// rwrist.
int find_wrist(const RuleContext& ctx, int side, int below) {
  for (int j = std::max(below, 0) + 1; j < ctx.skeleton.num_joints(); ++j) {
    if (!ctx.eligible(j) || ctx.info[j].part != Part::kHand) continue;
    if (below >= 0 && !ctx.is_descendant(j, below)) continue;
    if (below < 0 ? ctx.info[j].side != side : !ctx.on_side(j, side)) continue;
    return j;
  }
  return -1;
}

// The longest prefix of `candidates` (joint order) in which each joint lies below the previous.
std::vector<int> chain_of(const RuleContext& ctx, const std::vector<int>& candidates) {
  std::vector<int> chain;
  for (int j : candidates) {
    if (chain.empty() || ctx.is_descendant(j, chain.back())) chain.push_back(j);
  }
  return chain;
}

void find_fingers(const RuleContext& ctx, int side, ArmRig* rig) {
  std::array<std::vector<int>, kNumFingers> candidates;
  std::vector<int> mitten;
  for (int j = rig->wrist + 1; j < ctx.skeleton.num_joints(); ++j) {
    if (!ctx.is_descendant(j, rig->wrist) || !ctx.eligible(j) || !ctx.on_side(j, side)) continue;
    if (ctx.info[j].part == Part::kFinger) candidates[ctx.info[j].finger].push_back(j);
    if (ctx.info[j].part == Part::kMitten) mitten.push_back(j);
  }
  for (int f = 0; f < kNumFingers; ++f) rig->fingers[f] = chain_of(ctx, candidates[f]);

  // A skeleton with one joint chain for the four fingers (CMU rhand > rfingers) records it as the
  // middle finger, with the hand joints between the wrist and it as its metacarpal part.
  const bool four_fingers_empty = rig->fingers[1].empty() && rig->fingers[2].empty() &&
                                  rig->fingers[3].empty() && rig->fingers[4].empty();
  if (four_fingers_empty && !mitten.empty()) {
    std::vector<int> chain;
    for (int j = ctx.skeleton.joints[mitten[0]].parent; j > rig->wrist;
         j = ctx.skeleton.joints[j].parent) {
      if (ctx.eligible(j) && ctx.info[j].part == Part::kHand) chain.insert(chain.begin(), j);
    }
    for (int j : chain_of(ctx, mitten)) chain.push_back(j);
    rig->fingers[static_cast<int>(Finger::kMiddle)] = chain;
  }
}

int find_root(const RuleContext& ctx) {
  for (int j = 0; j < ctx.skeleton.num_joints(); ++j) {
    if (ctx.eligible(j) && ctx.info[j].part == Part::kHips) return j;
  }
  // No hips/pelvis name (GENEA's body_world > b_root): the first joint within the top
  // kMaxRootDepth levels where the hierarchy branches, i.e. where the spine and the legs meet.
  constexpr int kMaxRootDepth = 3;
  int j = 0;
  for (int depth = 0; depth < kMaxRootDepth; ++depth) {
    std::vector<int> kids;
    for (int c : ctx.skeleton.children(j)) {
      if (!ctx.skeleton.joints[c].end_site) kids.push_back(c);
    }
    if (kids.size() != 1) return j;
    j = kids[0];
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Overrides.

struct ParsedOverride {
  int joint = -1;
  RoleRef role;
};

Error rig_error(const Skeleton& skeleton, std::string what) {
  return Error(
      ErrorCode::kInvalidInput,
      "skeleton '" + (skeleton.name.empty() ? std::string("unnamed") : skeleton.name) + "'",
      std::move(what));
}

Status check_chain(const Skeleton& skeleton, const RuleContext& ctx, const std::vector<int>& chain,
                   const std::string& label) {
  for (size_t k = 1; k < chain.size(); ++k) {
    if (!ctx.is_descendant(chain[k], chain[k - 1])) {
      return rig_error(skeleton, label + " is not a chain from the hand outwards: '" +
                                     skeleton.joints[chain[k]].name + "' (" + label + "." +
                                     std::to_string(k + 1) + ") is not below '" +
                                     skeleton.joints[chain[k - 1]].name + "'");
    }
  }
  return {};
}

}  // namespace

Result<RigOverrides> parse_rig_overrides(std::string_view text, std::string_view source_name) {
  RigOverrides out;
  std::map<std::string, long> joint_lines;
  std::map<std::string, std::pair<std::string, long>> role_lines;
  long line_number = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t end = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    auto is_space = [](char c) {
      return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
    };
    while (!line.empty() && is_space(line.front())) line.remove_prefix(1);
    while (!line.empty() && is_space(line.back())) line.remove_suffix(1);
    if (line.empty()) {
      if (end == text.size()) break;
      continue;
    }
    size_t split = line.size();
    while (split > 0 && !is_space(line[split - 1])) --split;
    const std::string where = at_line(source_name, line_number);
    if (split == 0) {
      return Error(ErrorCode::kInvalidInput, where,
                   "expected `joint_name role`, found only '" + std::string(line) + "'");
    }
    const std::string_view role = line.substr(split);
    std::string_view name = line.substr(0, split);
    while (!name.empty() && is_space(name.back())) name.remove_suffix(1);
    const std::optional<RoleRef> parsed = parse_role(role);
    if (!parsed) return Error(ErrorCode::kInvalidInput, where, unknown_role_message(role));
    const std::string joint(name);
    const auto seen = joint_lines.find(joint);
    if (seen != joint_lines.end()) {
      return Error(
          ErrorCode::kInvalidInput, where,
          "joint '" + joint + "' is already assigned at line " + std::to_string(seen->second));
    }
    joint_lines[joint] = line_number;
    if (parsed->kind != RoleKind::kNone) {
      const auto taken = role_lines.find(std::string(role));
      if (taken != role_lines.end()) {
        return Error(ErrorCode::kInvalidInput, where,
                     "role " + std::string(role) + " is already given to '" + taken->second.first +
                         "' at line " + std::to_string(taken->second.second));
      }
      role_lines[std::string(role)] = {joint, line_number};
    }
    out.assignments.emplace_back(joint, std::string(role));
    if (end == text.size()) break;
  }
  return out;
}

Result<HandRig> find_hand_rig(const Skeleton& skeleton, const RigOverrides& overrides) {
  if (skeleton.joints.empty()) return rig_error(skeleton, "skeleton has no joints");
  RuleContext ctx{skeleton, {}, {}};
  ctx.info.reserve(skeleton.joints.size());
  ctx.blocked.resize(skeleton.joints.size());
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const Joint& joint = skeleton.joints[j];
    ctx.info.push_back(joint.end_site ? NameInfo{} : classify(joint.name));
    ctx.blocked[j] = joint.end_site;
  }

  std::vector<ParsedOverride> parsed;
  for (const auto& [name, role_text] : overrides.assignments) {
    const int joint = skeleton.find(name);
    if (joint < 0) {
      return rig_error(skeleton,
                       "rig override names joint '" + name + "', which the skeleton does not have");
    }
    const std::optional<RoleRef> role = parse_role(role_text);
    if (!role) return rig_error(skeleton, unknown_role_message(role_text));
    ctx.blocked[joint] = true;
    parsed.push_back({joint, *role});
  }

  HandRig rig;
  rig.root = find_root(ctx);
  for (const ParsedOverride& o : parsed) {
    if (o.role.kind == RoleKind::kRoot) rig.root = o.joint;
  }

  for (int side = 0; side < 2; ++side) {
    ArmRig& arm = rig.arms[side];
    auto overridden = [&](RoleKind kind) {
      for (const ParsedOverride& o : parsed) {
        if (o.role.kind == kind && o.role.side == side) return o.joint;
      }
      return -1;
    };
    arm.elbow = overridden(RoleKind::kElbow);
    if (arm.elbow < 0) arm.elbow = find_elbow(ctx, side);
    arm.shoulder = overridden(RoleKind::kShoulder);
    if (arm.shoulder < 0 && arm.elbow >= 0) arm.shoulder = find_shoulder(ctx, side, arm.elbow);
    arm.wrist = overridden(RoleKind::kWrist);
    if (arm.wrist < 0) arm.wrist = find_wrist(ctx, side, arm.elbow);
    if (arm.wrist >= 0) find_fingers(ctx, side, &arm);

    for (int f = 0; f < kNumFingers; ++f) {
      std::vector<ParsedOverride> placed;
      for (const ParsedOverride& o : parsed) {
        if (o.role.kind == RoleKind::kFinger && o.role.side == side && o.role.finger == f) {
          placed.push_back(o);
        }
      }
      std::stable_sort(placed.begin(), placed.end(),
                       [](const ParsedOverride& a, const ParsedOverride& b) {
                         return a.role.position < b.role.position;
                       });
      std::vector<int>& chain = arm.fingers[f];
      const std::string label = std::string(side_name(static_cast<Side>(side))) + "." +
                                finger_name(static_cast<Finger>(f));
      for (const ParsedOverride& o : placed) {
        const size_t index = static_cast<size_t>(o.role.position - 1);
        if (index > chain.size()) {
          return rig_error(skeleton, "rig override puts '" + skeleton.joints[o.joint].name +
                                         "' at " + label + "." + std::to_string(o.role.position) +
                                         " but " + label + " has only " +
                                         std::to_string(chain.size()) + " joints before it");
        }
        chain.insert(chain.begin() + static_cast<long>(index), o.joint);
      }
      if (!placed.empty()) MOTIONDB_TRY_STATUS(check_chain(skeleton, ctx, chain, label));
    }
  }
  return rig;
}

}  // namespace motiondb
