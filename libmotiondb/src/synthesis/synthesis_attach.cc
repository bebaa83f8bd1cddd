// Attaching finger chains to a query side that has none: the source's chains, carried onto the
// query's wrist through the hand map (lengths scaled by the forearms), replace the wrist's End
// Sites; the body keeps its channels bit for bit.
#include <set>

#include "synthesis_internal.h"

namespace motiondb::synthesis_internal {

namespace {

std::vector<ChannelType> rotation_channels_like(const Joint& joint) {
  std::vector<ChannelType> out;
  for (ChannelType type : joint.channels) {
    if (is_rotation(type)) out.push_back(type);
  }
  if (out.size() == 3) return out;
  return {ChannelType::kZrotation, ChannelType::kYrotation, ChannelType::kXrotation};
}

std::string unique_name(const std::string& wanted, std::set<std::string>* names) {
  const std::string base = wanted.empty() ? std::string("finger") : wanted;
  std::string name = base;
  for (int n = 2; names->count(name) > 0; ++n) name = base + "_" + std::to_string(n);
  names->insert(name);
  return name;
}

// Rebuilds the query skeleton depth-first, emitting the planned chains where a wrist closes.
class Attacher {
 public:
  Attacher(const Motion& query, const HandRig& query_rig,
           const std::array<std::optional<AttachPlan>, 2>& plans)
      : query_(query), in_(query.skeleton), query_rig_(query_rig), plans_(plans) {
    for (int s = 0; s < 2; ++s) {
      if (plans[s]) wrists_[s] = query_rig.arms[s].wrist;
    }
    for (const Joint& joint : in_.joints) {
      if (!joint.end_site) names_.insert(joint.name);
    }
    old_to_new_.assign(static_cast<size_t>(in_.num_joints()), -1);
  }

  Result<AttachedSkeleton> run() {
    Skeleton& skeleton = out_.motion.skeleton;
    skeleton.name = in_.name;
    skeleton.metres_per_unit = in_.metres_per_unit;
    rebuild();
    copy_channels();
    remap_rig();
    const Status valid = skeleton.validate(std::string(kWhere) + ": attached skeleton");
    if (!valid.ok()) {
      return Error(ErrorCode::kInternal, valid.error().where(), valid.error().what());
    }
    return std::move(out_);
  }

 private:
  int planned_side(int joint) const {
    for (int s = 0; s < 2; ++s) {
      if (wrists_[s] >= 0 && wrists_[s] == joint) return s;
    }
    return -1;
  }

  int emit(Joint joint) {
    Skeleton& skeleton = out_.motion.skeleton;
    joint.first_channel = column_;
    column_ += static_cast<int>(joint.channels.size());
    skeleton.joints.push_back(std::move(joint));
    return skeleton.num_joints() - 1;
  }

  void emit_chains(int side, int new_wrist) {
    const AttachPlan& plan = *plans_[side];
    const Skeleton& source = plan.source->motion->skeleton;
    const PoseTrack& rest = plan.source->rest;
    const ArmRig& source_arm = plan.source->rig->arm(plan.source_side);
    const Eigen::Matrix3d to_query = plan.map->scale * plan.map->linear;
    for (int f = 0; f < kNumFingers; ++f) {
      int parent = new_wrist;
      int previous_source = source_arm.wrist;
      for (int source_joint : source_arm.fingers[f]) {
        Joint joint;
        joint.name = unique_name(source.joints[source_joint].name, &names_);
        joint.parent = parent;
        joint.offset =
            to_query * (rest.position(0, source_joint) - rest.position(0, previous_source));
        joint.channels = rotation_channels_like(source.joints[source_joint]);
        parent = emit(std::move(joint));
        new_fingers_[side][f].push_back(parent);
        previous_source = source_joint;
      }
      if (source_arm.fingers[f].empty()) continue;
      Joint tip;
      tip.end_site = true;
      tip.parent = parent;
      for (int child : source.children(previous_source)) {
        if (source.joints[child].end_site) {
          tip.offset = to_query * (rest.position(0, child) - rest.position(0, previous_source));
          break;
        }
      }
      emit(std::move(tip));
    }
  }

  // Emits a query joint; its channel columns are copied later.
  void open(int j, std::vector<std::pair<int, size_t>>* stack) {
    Joint joint = in_.joints[j];
    joint.parent = joint.parent < 0 ? -1 : old_to_new_[joint.parent];
    const int old_column = joint.first_channel;
    const int width = static_cast<int>(joint.channels.size());
    const int index = emit(std::move(joint));
    old_to_new_[j] = index;
    if (width > 0) {
      copied_columns_.emplace_back(old_column, out_.motion.skeleton.joints[index].first_channel);
      copied_widths_.push_back(width);
    }
    stack->push_back({j, 0});
  }

  // Depth-first over the query joints (parents before children, children in order); a planned
  // wrist drops its End Sites and gets the chains when it closes.
  void rebuild() {
    const int n = in_.num_joints();
    std::vector<std::vector<int>> children(static_cast<size_t>(n));
    for (int j = 1; j < n; ++j) children[in_.joints[j].parent].push_back(j);
    std::vector<std::pair<int, size_t>> stack;  // (joint, next child)
    open(0, &stack);
    while (!stack.empty()) {
      auto& [joint, next_child] = stack.back();
      if (next_child < children[joint].size()) {
        const int child = children[joint][next_child++];
        const bool dropped = in_.joints[child].end_site && planned_side(joint) >= 0;
        if (!dropped) open(child, &stack);
        continue;
      }
      const int closed = joint;
      stack.pop_back();
      const int side = planned_side(closed);
      if (side >= 0) emit_chains(side, old_to_new_[closed]);
    }
  }

  void copy_channels() {
    out_.motion.frame_time = query_.frame_time;
    out_.motion.channels = ChannelMatrix::Zero(query_.num_frames(), column_);
    for (size_t k = 0; k < copied_columns_.size(); ++k) {
      out_.motion.channels.middleCols(copied_columns_[k].second, copied_widths_[k]) =
          query_.channels.middleCols(copied_columns_[k].first, copied_widths_[k]);
    }
  }

  void remap_rig() {
    auto remap = [&](int joint) { return joint < 0 ? -1 : old_to_new_[joint]; };
    out_.rig.root = remap(query_rig_.root);
    for (int s = 0; s < 2; ++s) {
      const ArmRig& arm = query_rig_.arms[s];
      ArmRig& mapped = out_.rig.arms[s];
      mapped.shoulder = remap(arm.shoulder);
      mapped.elbow = remap(arm.elbow);
      mapped.wrist = remap(arm.wrist);
      for (int f = 0; f < kNumFingers; ++f) {
        if (plans_[s]) {
          mapped.fingers[f] = new_fingers_[s][f];
        } else {
          for (int joint : arm.fingers[f]) mapped.fingers[f].push_back(remap(joint));
        }
      }
    }
  }

  const Motion& query_;
  const Skeleton& in_;
  const HandRig& query_rig_;
  const std::array<std::optional<AttachPlan>, 2>& plans_;
  std::array<int, 2> wrists_ = {-1, -1};
  AttachedSkeleton out_;
  std::set<std::string> names_;
  std::vector<int> old_to_new_;
  std::vector<std::pair<int, int>> copied_columns_;  // (old first column, new first column)
  std::vector<int> copied_widths_;
  std::array<std::array<std::vector<int>, kNumFingers>, 2> new_fingers_;
  int column_ = 0;
};

}  // namespace

Result<AttachedSkeleton> attach_fingers(const Motion& query, const HandRig& query_rig,
                                        const std::array<std::optional<AttachPlan>, 2>& plans) {
  return Attacher(query, query_rig, plans).run();
}

}  // namespace motiondb::synthesis_internal
