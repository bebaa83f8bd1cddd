// FingerFiller (finger_filler.h). Neither SQLite connections nor take caches are shared between
// threads: a call borrows an idle worker (a read-only connection and the TakeCache of the store
// takes whole-gesture matching and synthesis read through it), or opens one, and gives it back
// when it returns; a worker's cache is emptied then once it holds more than kMaxCachedTakes.
#include "motiondb/finger_filler.h"

#include <exception>
#include <mutex>
#include <new>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "motiondb/indexing.h"
#include "motiondb/instance_matching.h"
#include "motiondb/store.h"

namespace motiondb {

namespace {

// Bounded, so that a store of many large takes never ends up wholly in memory; cleared only
// between calls (the pointers synthesis holds stay valid during one).
constexpr std::size_t kMaxCachedTakes = 256;

struct Worker {
  Store store;
  TakeCache takes;
};

}  // namespace

struct FingerFiller::State {
  State(std::filesystem::path store_path, const FillerOptions& filler_options, LoadedIndices loaded,
        SegmentationOptions store_segmentation, InstanceCalibration store_calibration)
      : path(std::move(store_path)),
        options(filler_options),
        indices(std::move(loaded)),
        segmentation(std::move(store_segmentation)),
        calibration(store_calibration) {}

  const std::filesystem::path path;
  const FillerOptions options;
  const LoadedIndices indices;
  const SegmentationOptions segmentation;
  const InstanceCalibration calibration;

  std::mutex lock;  // guards idle
  std::vector<std::unique_ptr<Worker>> idle;

  // A worker borrowed for one call; returned to `idle` when it goes.
  class Lease {
   public:
    Lease(State* state, std::unique_ptr<Worker> worker)
        : state_(state), worker_(std::move(worker)) {}
    Lease(Lease&&) noexcept = default;
    Lease& operator=(Lease&&) = delete;
    ~Lease() {
      if (!worker_) return;
      if (worker_->takes.size() > kMaxCachedTakes) worker_->takes.clear();
      const std::lock_guard<std::mutex> guard(state_->lock);
      state_->idle.push_back(std::move(worker_));
    }
    Worker& worker() const { return *worker_; }

   private:
    State* state_;
    std::unique_ptr<Worker> worker_;
  };

  Result<Lease> borrow() {
    {
      const std::lock_guard<std::mutex> guard(lock);
      if (!idle.empty()) {
        std::unique_ptr<Worker> worker = std::move(idle.back());
        idle.pop_back();
        return Lease(this, std::move(worker));
      }
    }
    MOTIONDB_TRY(Store store, Store::open(path, StoreOptions::existing_read_only()));
    return Lease(this, std::make_unique<Worker>(Worker{std::move(store), {}}));
  }

  Result<QueryResult> query(Worker& worker, const Motion& body, const HandRig& rig) const {
    return query_motion(worker.store, indices, body, rig, options.query, segmentation,
                        &worker.takes);
  }

  Result<FilledMotion> synthesize(Worker& worker, const Motion& body, const HandRig& rig,
                                  const QueryResult& matches) const {
    std::set<std::int64_t> used;
    auto sources = [&](std::int64_t take_id) -> Result<FingerSource> {
      used.insert(take_id);
      MOTIONDB_TRY(const StoredTake* take, worker.takes.take(worker.store, take_id));
      return FingerSource{&take->motion, &take->rig};
    };
    MOTIONDB_TRY(const auto plan, plan_fingers(worker.store, matches, body.frame_time, segmentation,
                                               calibration, options.plan, &worker.takes));
    MOTIONDB_TRY(SynthesisResult synthesized,
                 synthesize_fingers(body, rig, plan, sources, options.synthesis));
    return FilledMotion{std::move(synthesized.motion), std::move(synthesized.rig), used.size()};
  }
};

namespace {

Error out_of_memory() { return Error(ErrorCode::kLimitExceeded, "fill", "out of memory"); }

// A bug of ours or of a library's: the call fails, the filler stays usable.
Error internal_error(const std::exception& e) {
  return Error(ErrorCode::kInternal, "fill", std::string("internal error: ") + e.what());
}

}  // namespace

FingerFiller::FingerFiller(std::unique_ptr<State> state) : state_(std::move(state)) {}
FingerFiller::FingerFiller(FingerFiller&& other) noexcept = default;
FingerFiller& FingerFiller::operator=(FingerFiller&& other) noexcept = default;
FingerFiller::~FingerFiller() = default;

Result<FingerFiller> FingerFiller::open(const std::filesystem::path& store,
                                        const FillerOptions& options) {
  if (options.query.k < 1) return Error(ErrorCode::kInvalidInput, "query", "k must be at least 1");
  MOTIONDB_TRY_STATUS(check_finger_plan_options(options.plan));
  MOTIONDB_TRY_STATUS(options.synthesis.validate());
  try {
    MOTIONDB_TRY(Store first, Store::open(store, StoreOptions::existing_read_only()));
    IndexLoadRequest load;
    if (!options.index_dir.empty()) load.index_dir = options.index_dir;
    MOTIONDB_TRY(LoadedIndices indices, load_store_indices(first, load));
    MOTIONDB_TRY(SegmentationOptions segmentation, store_segmentation_options(first));
    auto worker = std::make_unique<Worker>(Worker{std::move(first), {}});
    MOTIONDB_TRY(std::optional<InstanceCalibration> calibration,
                 worker->store.get_instance_calibration(indices.model_id));
    if (!calibration) {
      MOTIONDB_TRY(calibration,
                   calibrate_instances(worker->store, indices, options.query, &worker->takes));
    }
    auto state = std::make_unique<State>(store, options, std::move(indices),
                                         std::move(segmentation), *calibration);
    state->idle.push_back(std::move(worker));
    return FingerFiller(std::move(state));
  } catch (const std::bad_alloc&) {
    return out_of_memory();
  } catch (const std::exception& e) {
    return internal_error(e);
  }
}

Result<QueryResult> FingerFiller::query(const Motion& body) const {
  MOTIONDB_TRY(const HandRig rig, query_rig(body.skeleton, "query motion"));
  return query(body, rig);
}

Result<QueryResult> FingerFiller::query(const Motion& body, const HandRig& rig) const {
  try {
    MOTIONDB_TRY(const State::Lease lease, state_->borrow());
    return state_->query(lease.worker(), body, rig);
  } catch (const std::bad_alloc&) {
    return out_of_memory();
  } catch (const std::exception& e) {
    return internal_error(e);
  }
}

Result<Motion> FingerFiller::fill(const Motion& body) const {
  MOTIONDB_TRY(const HandRig rig, query_rig(body.skeleton, "query motion"));
  try {
    MOTIONDB_TRY(const State::Lease lease, state_->borrow());
    MOTIONDB_TRY(const QueryResult matches, state_->query(lease.worker(), body, rig));
    MOTIONDB_TRY(FilledMotion filled, state_->synthesize(lease.worker(), body, rig, matches));
    return std::move(filled.motion);
  } catch (const std::bad_alloc&) {
    return out_of_memory();
  } catch (const std::exception& e) {
    return internal_error(e);
  }
}

Result<FilledMotion> FingerFiller::synthesize(const Motion& body, const HandRig& rig,
                                              const QueryResult& matches) const {
  try {
    MOTIONDB_TRY(const State::Lease lease, state_->borrow());
    return state_->synthesize(lease.worker(), body, rig, matches);
  } catch (const std::bad_alloc&) {
    return out_of_memory();
  } catch (const std::exception& e) {
    return internal_error(e);
  }
}

std::int64_t FingerFiller::model_id() const { return state_->indices.model_id; }
const std::string& FingerFiller::note() const { return state_->indices.note; }
const InstanceCalibration& FingerFiller::calibration() const { return state_->calibration; }
const FillerOptions& FingerFiller::options() const { return state_->options; }

}  // namespace motiondb
