// How a model is configured: which features it reads, whether an RBM transforms them, how the
// metric's triplets are formed and regularized, and the numbers of each learning step. A default
// ModelSpec is the default model; named presets (the paper's pipeline, Jörg et al. 2012, the
// finger-motion configuration, the equal-weight baselines, ...) change some of its settings, and
// every configuration of `motiondb index`, `motiondb evaluate` and the finger protocol is one of
// them with the user's `--set key=value` settings. Stored with each model as text (to_string).
#ifndef MOTIONDB_MODEL_SPEC_H_
#define MOTIONDB_MODEL_SPEC_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/features.h"
#include "motiondb/metric.h"
#include "motiondb/rbm.h"
#include "motiondb/segmentation.h"

namespace motiondb {

// Which description of a segment the model reads.
enum class FeatureSet {
  kPaper69,    // the 69 features of features.h
  kJorgWrist,  // Jörg et al. 2012: wrist position and orientation (jorg_features in features.h)
  kPaper69Context,  // the 69 and the context family (the other hand, where both wrists are)
  kExtended,        // the 69, context and wrist_pose: 133 values (doc/features.md)
};
// "paper69", "jorg_wrist", "paper69+context", "paper69+context+wrist_pose"
const char* feature_set_name(FeatureSet set);
Result<FeatureSet> parse_feature_set(std::string_view name);
// Number of values per segment.
int feature_set_dimension(FeatureSet set);

// The row a model of feature set `set` reads for one segment: the 69, then the set's families in
// the order of features.h (context, wrist_pose). kNotFound if the set needs the extra families
// and `extra` is empty (a store from before they existed: `motiondb segment` computes them);
// kInvalidInput for kJorgWrist, which is computed from the take, not stored.
Result<Eigen::RowVectorXd> feature_row(FeatureSet set, const FeatureVector& features,
                                       const std::optional<ExtraFeatureVector>& extra);

// How the metric's triplets are formed from gesture labels.
enum class TripletRule {
  kUniform,     // the paper's: (f, g) pairs drawn uniformly (labelled_triplets)
  kNeighbours,  // target neighbours and impostors (neighbour_triplets)
  // target neighbours in finger space, impostors the arm space ranks above them
  // (finger_neighbour_triplets; TrainingSet::finger); C and k scored by finger error
  kFingerNeighbours,
};
// "uniform", "neighbours", "finger-neighbours"
const char* triplet_rule_name(TripletRule rule);
Result<TripletRule> parse_triplet_rule(std::string_view name);

// The a0 of the metric's regularizer 1/2 ||a - a0||^2 (MetricOptions::prior_ones).
enum class WeightPrior {
  kZero,       // the paper's 1/2 ||a||^2
  kEuclidean,  // a0 = 1 on the standardized inputs (on the hidden units when they are all the
               // metric sees), 0 on RBM hidden units next to the inputs
};
const char* weight_prior_name(WeightPrior prior);  // "zero", "euclidean"
Result<WeightPrior> parse_weight_prior(std::string_view name);

// The RBM and triplet settings of the pipeline (ModelSpec::rbm, ModelSpec::triplets).
RbmOptions pipeline_rbm_options();
TripletOptions pipeline_triplet_options();

// A default ModelSpec is the default model: what `motiondb index` trains on a labelled store and
// `motiondb evaluate` calls "full". The 69, context and wrist_pose features; the metric over the
// standardized inputs and the RBM's hidden units together, with the Euclidean prior;
// target-neighbour triplets from other takes of the same hand; C and k by inner cross-validation
// (doc/learning.md has the measurements behind each choice). Other configurations are presets
// (model_presets below) applied to it.
struct ModelSpec {
  FeatureSet feature_set = FeatureSet::kExtended;
  Scheme scheme = Scheme::kFivePhase;
  bool use_rbm = true;        // false: standardized features go to the metric directly
  bool learn_weights = true;  // false: every weight is 1 (plain Euclidean on the transform)
  // Standardized features z = (x - mean) / stddev are clipped to [-feature_clip, feature_clip]
  // before the RBM or the metric sees them; 0 = no clipping. The 69 features are heavy-tailed
  // (|z| up to 51 on the Bandai captures): unclipped, one outlier row drives the Gaussian RBM's
  // reconstruction error past its divergence threshold and gives the SVM triplets with huge
  // delta, which the dual solver crawls over. doc/evaluation.md has the measurements. A stored
  // spec without this key (written before it existed) parses as 0, its old behaviour.
  double feature_clip = 3.0;
  // The pipeline's RBM defaults differ from RbmOptions' (the paper's Table 2 but for lr1 0.01) in
  // the learning rates: the paper's 0.05 / 0.1 diverge on standardized features with Gaussian
  // visible units (measured on the default set: reconstruction error 2e72 after one epoch), and
  // lr1 = 0.01 still diverged on a fold of the default set (epoch 3); pipeline_rbm_options() has
  // lr1 0.005 and lr2 0.01, which train stably on clipped features (doc/evaluation.md).
  RbmOptions rbm = pipeline_rbm_options();
  MetricOptions metric;
  // 20000 triplets per phase: training time stays in seconds at 750 dimensions.
  TripletOptions triplets = pipeline_triplet_options();
  int min_phase_segments = 3;  // phases with fewer training segments get no metric
  // The RBM trains on at most this many rows: a uniform sample without replacement, seeded by
  // rbm.seed, kept in row order (0 = every row). Its cost is linear in the rows (50 epochs x 53 us
  // per row at 750 hidden units), and 50,000 rows of 69 features already fix its 52,500 weights
  // many times over; a one-million-segment store then trains in minutes, not hours
  // (doc/performance.md, section 6). Standardization statistics and metric triplets still use
  // every row. A stored spec without this key (written before it existed) parses as 0.
  std::int64_t rbm_max_rows = 50000;

  // --- Learning the metric beyond the paper (doc/learning.md). A stored spec without these keys
  // (written before they existed) parses as the paper's pipeline as first configured: uniform
  // triplets, the zero prior, hidden units only, either hand, no inner folds. ---
  TripletRule triplet_rule = TripletRule::kNeighbours;
  int targets = 3;     // neighbours: k target neighbours per reference
  int impostors = 10;  // neighbours: impostors per reference
  WeightPrior prior = WeightPrior::kEuclidean;
  // With an RBM: the metric weighs the standardized inputs and the hidden units side by side
  // ([z, h]), so that the learned weights choose between them; false: the hidden units only.
  bool rbm_inputs = true;
  // Triplets only among segments of one hand, and the search then compares same-hand segments.
  bool same_hand = true;
  // C (and k, for neighbour triplets) chosen per phase by cross-validation over the training
  // rows, grouped (TrainingSet::groups): each candidate is scored by the 1-nearest-neighbour
  // gesture accuracy on the held-out groups. 0 inner folds: metric.c and targets as given.
  int inner_folds = 3;
  std::vector<double> c_grid = {1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1};
  std::vector<int> k_grid = {1, 3, 5};
  // The metric of a phase learns from a seeded sample of at most this many of its rows (0: all):
  // neighbour triplets and the inner folds cost rows x rows.
  std::int64_t metric_max_rows = 20000;

  // Every setting as key=value, joined by ';': "feature_set=paper69;scheme=five_phase;...". The
  // text the model table stores (doc/schema.md); keys and values are those of set().
  std::string to_string() const;
  // A stored spec (to_string's text, possibly of an older motiondb): each key it lacks takes the
  // value that key's behaviour had before it existed (feature_clip, rbm_max_rows and
  // metric_max_rows 0; the learning keys above as stated there), then validate(). kInvalidInput
  // naming an unknown key or a value that does not parse.
  static Result<ModelSpec> parse(std::string_view text);
  // Changes the settings `settings` names, "key=value" items separated by ';' (the keys of
  // to_string: `motiondb index --set` and the presets), leaving the others as they are; then
  // validate(). kInvalidInput naming the item that is unknown or does not parse, or the first
  // setting out of range.
  Status set(std::string_view settings);
  // kInvalidInput naming the first setting out of range: every range check of a spec is here.
  Status validate() const;
};

// A named configuration: the settings it changes in the spec it is applied to, as ModelSpec::set
// reads them.
struct ModelPreset {
  const char* name;
  const char* settings;  // "key=value;..." ("" for full, the default itself)
  const char* summary;   // one line for --help and the docs
  bool compared;         // one of `motiondb evaluate`'s default configurations
};

// Every preset: the compared ones in the order `motiondb evaluate` reports them — full (the
// default model), paper (the paper's 69 features beside the RBM's hidden units, uniform triplets,
// the regularizer 1/2 ||a||^2, matches of either hand), no-rbm, jorg2012 (Jörg et al. 2012: wrist
// features, two-phase segments, equal weights), euclidean, euclidean-extended — then
// finger-motion (what a store without labels trains), finger-neighbours (the finger protocol's
// finger-space metric) and evaluate's diagnostics (jorg-five-phase, euclidean-two-phase,
// euclidean-clipped, paper-hidden-only). The equal-weight ones standardize without clipping.
const std::vector<ModelPreset>& model_presets();

// `base` with the settings of the preset called `name`; kInvalidInput listing the presets for an
// unknown name.
Result<ModelSpec> apply_model_preset(ModelSpec base, std::string_view name);

}  // namespace motiondb

#endif  // MOTIONDB_MODEL_SPEC_H_
