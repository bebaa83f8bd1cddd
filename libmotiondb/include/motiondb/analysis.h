// Segments and features of the takes in a store: the step between import and learning. Import runs
// it for each new take inside the take's own transaction (segmenting_hook); `motiondb segment`
// recomputes every take's segments after a parameter change, atomically (resegment_store).
#ifndef MOTIONDB_ANALYSIS_H_
#define MOTIONDB_ANALYSIS_H_

#include <cstddef>
#include <functional>

#include "motiondb/error.h"
#include "motiondb/features.h"
#include "motiondb/import.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"

namespace motiondb {

// Segments one stored take (both schemes, every hand with an arm), computes the features and
// inserts them, labelled with the take's gesture. Must run inside a transaction or is atomic alone.
Status segment_stored_take(Store& store, TakeId take, const Motion& motion, const HandRig& rig,
                           const SegmentationOptions& options);

// An ImportOptions::after_insert that calls segment_stored_take with these options.
AfterInsert segmenting_hook(const SegmentationOptions& options);

struct ResegmentReport {
  int takes = 0;
  std::int64_t five_phase_segments = 0;
  std::int64_t two_phase_segments = 0;
};

// Deletes every segment and recomputes all of them with `options`, in one transaction: afterwards
// every take is segmented with the new settings, or (on any error) the store is unchanged.
// on_take (optional) is called after each take with (done, total).
Result<ResegmentReport> resegment_store(
    Store& store, const SegmentationOptions& options,
    const std::function<void(std::size_t, std::size_t)>& on_take = {});

}  // namespace motiondb

#endif  // MOTIONDB_ANALYSIS_H_
