// FingerFiller (finger_filler.h). SQLite connections are not shared between threads: a call
// borrows an idle read-only connection or opens one, and gives it back when it returns. Source
// takes are shared through one cache of shared pointers: a call keeps the takes it uses alive
// itself, so the cache may be emptied (it is bounded) while other calls synthesize from them.
#include "motiondb/finger_filler.h"

#include <exception>
#include <map>
#include <mutex>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "motiondb/indexing.h"
#include "motiondb/store.h"

namespace motiondb {

namespace {

// Bounded, so that a store of many large takes never ends up wholly in memory.
constexpr std::size_t kMaxCachedTakes = 256;

using TakeMap = std::map<std::int64_t, std::shared_ptr<const StoredTake>>;

}  // namespace

struct FingerFiller::State {
  State(std::filesystem::path store_path, const FillerOptions& filler_options, LoadedIndices loaded,
        SegmentationOptions store_segmentation)
      : path(std::move(store_path)),
        options(filler_options),
        indices(std::move(loaded)),
        segmentation(std::move(store_segmentation)) {}

  const std::filesystem::path path;
  const FillerOptions options;
  const LoadedIndices indices;
  const SegmentationOptions segmentation;

  std::mutex lock;  // guards idle and takes
  std::vector<std::unique_ptr<Store>> idle;
  TakeMap takes;

  // A connection borrowed for one call; returned to `idle` when it goes.
  class Lease {
   public:
    Lease(State* state, std::unique_ptr<Store> store) : state_(state), store_(std::move(store)) {}
    Lease(Lease&&) noexcept = default;
    Lease& operator=(Lease&&) = delete;
    ~Lease() {
      if (!store_) return;
      const std::lock_guard<std::mutex> guard(state_->lock);
      state_->idle.push_back(std::move(store_));
    }
    Store& store() const { return *store_; }

   private:
    State* state_;
    std::unique_ptr<Store> store_;
  };

  Result<Lease> borrow() {
    {
      const std::lock_guard<std::mutex> guard(lock);
      if (!idle.empty()) {
        std::unique_ptr<Store> store = std::move(idle.back());
        idle.pop_back();
        return Lease(this, std::move(store));
      }
    }
    MOTIONDB_TRY(Store store, Store::open(path, StoreOptions::existing_read_only()));
    return Lease(this, std::make_unique<Store>(std::move(store)));
  }

  // The take from the cache, or loaded through `store` and cached.
  Result<std::shared_ptr<const StoredTake>> take(const Store& store, std::int64_t take_id) {
    {
      const std::lock_guard<std::mutex> guard(lock);
      const auto it = takes.find(take_id);
      if (it != takes.end()) return it->second;
    }
    MOTIONDB_TRY(StoredTake loaded, store.load_take(take_id));
    auto shared = std::make_shared<const StoredTake>(std::move(loaded));
    const std::lock_guard<std::mutex> guard(lock);
    if (takes.size() >= kMaxCachedTakes) takes.clear();
    return takes.emplace(take_id, std::move(shared)).first->second;
  }

  Result<QueryResult> query(const Store& store, const Motion& body, const HandRig& rig) const {
    return query_motion(store, indices, body, rig, options.query, segmentation);
  }

  Result<FilledMotion> synthesize(const Store& store, const Motion& body, const HandRig& rig,
                                  const QueryResult& matches) {
    TakeMap used;  // keeps every take synthesis points into alive for the call
    auto sources = [&](std::int64_t take_id) -> Result<FingerSource> {
      auto it = used.find(take_id);
      if (it == used.end()) {
        MOTIONDB_TRY(std::shared_ptr<const StoredTake> loaded, take(store, take_id));
        it = used.emplace(take_id, std::move(loaded)).first;
      }
      return FingerSource{&it->second->motion, &it->second->rig};
    };
    MOTIONDB_TRY(
        SynthesisResult synthesized,
        synthesize_fingers(body, rig, finger_candidates(matches), sources, options.synthesis));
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
  MOTIONDB_TRY_STATUS(options.synthesis.validate());
  try {
    MOTIONDB_TRY(Store first, Store::open(store, StoreOptions::existing_read_only()));
    MOTIONDB_TRY(LoadedIndices indices, load_store_indices(first));
    MOTIONDB_TRY(SegmentationOptions segmentation, store_segmentation_options(first));
    auto state =
        std::make_unique<State>(store, options, std::move(indices), std::move(segmentation));
    state->idle.push_back(std::make_unique<Store>(std::move(first)));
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
    return state_->query(lease.store(), body, rig);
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
    MOTIONDB_TRY(const QueryResult matches, state_->query(lease.store(), body, rig));
    MOTIONDB_TRY(FilledMotion filled, state_->synthesize(lease.store(), body, rig, matches));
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
    return state_->synthesize(lease.store(), body, rig, matches);
  } catch (const std::bad_alloc&) {
    return out_of_memory();
  } catch (const std::exception& e) {
    return internal_error(e);
  }
}

std::int64_t FingerFiller::model_id() const { return state_->indices.model_id; }
const std::string& FingerFiller::note() const { return state_->indices.note; }
const FillerOptions& FingerFiller::options() const { return state_->options; }

}  // namespace motiondb
