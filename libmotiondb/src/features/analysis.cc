#include "motiondb/analysis.h"

#include <array>
#include <string>
#include <vector>

namespace motiondb {

Status segment_stored_take(Store& store, TakeId take, const Motion& motion, const HandRig& rig,
                           const SegmentationOptions& options) {
  MOTIONDB_TRY(const TakeRecord record, store.get_take(take));
  Result<std::vector<DescribedSegment>> described = describe_take(motion, rig, options);
  if (!described.ok()) {
    return Error(described.error().code(), record.name, described.error().to_string());
  }
  MOTIONDB_TRY(const std::int64_t params, store.insert_segmentation_params(options.to_string()));
  MOTIONDB_TRY_STATUS(store.insert_segments(take, params, described.value(), record.gesture));
  std::array<std::vector<Segment>, 2> five_phase;
  for (const DescribedSegment& d : described.value()) {
    if (d.scheme == Scheme::kFivePhase)
      five_phase[static_cast<int>(d.segment.hand)].push_back(d.segment);
  }
  MOTIONDB_TRY(const std::vector<GestureInstance> instances,
               find_gesture_instances(five_phase, options));
  return store.insert_gesture_instances(take, params, instances, record.gesture);
}

AfterInsert segmenting_hook(const SegmentationOptions& options) {
  return [options](Store& store, TakeId take, const Motion& motion, const HandRig& rig) {
    return segment_stored_take(store, take, motion, rig, options);
  };
}

Result<ResegmentReport> resegment_store(
    Store& store, const SegmentationOptions& options,
    const std::function<void(std::size_t, std::size_t)>& on_take) {
  MOTIONDB_TRY(const std::vector<TakeRecord> takes, store.list_takes());
  MOTIONDB_TRY(Transaction transaction, store.begin());
  MOTIONDB_TRY_STATUS(store.delete_all_segments());
  ResegmentReport report;
  for (size_t i = 0; i < takes.size(); ++i) {
    MOTIONDB_TRY(const StoredTake stored, store.load_take(takes[i].id));
    MOTIONDB_TRY_STATUS(
        segment_stored_take(store, takes[i].id, stored.motion, stored.rig, options));
    ++report.takes;
    if (on_take) on_take(i + 1, takes.size());
  }
  MOTIONDB_TRY(report.five_phase_segments, store.count_segments(Scheme::kFivePhase));
  MOTIONDB_TRY(report.two_phase_segments, store.count_segments(Scheme::kTwoPhase));
  MOTIONDB_TRY_STATUS(transaction.commit());
  return report;
}

}  // namespace motiondb
