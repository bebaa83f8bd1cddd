// The report formats of evaluation.h: JSON (doc/evaluation.md is the normative layout), text
// tables, and the two SVG figures (confusion matrix, grid plot).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <locale>
#include <sstream>

#include "motiondb/eval/evaluation.h"
#include "motiondb/json.h"
#include "svg_writer.h"
#include "util/json_writer.h"

namespace motiondb {
namespace {

// ---- JSON ----------------------------------------------------------------------------------

// Insertion-ordered objects: the layout of doc/evaluation.md, key by key (json_writer.h).
using json_writer::dump;
using json_writer::Json;
using json_writer::text;

Json text_array(const std::vector<std::string>& values) {
  Json out = Json::array();
  for (const std::string& value : values) out.push_back(text(value));
  return out;
}

Json tally_json(const Tally& tally) {
  Json out;
  out["segments"] = tally.count;
  out["correct"] = tally.correct;
  out["accuracy"] = tally.accuracy();
  return out;
}

Json spec_settings_json(const ModelSpec& spec) {
  Json out;
  out["spec"] = text(spec.to_string());
  out["hidden"] = spec.rbm.hidden;
  out["epochs"] = spec.rbm.epochs;
  out["batch_size"] = spec.rbm.batch_size;
  out["cd_k"] = spec.rbm.cd_k;
  out["lr1"] = spec.rbm.weight_learning_rate;
  out["lr2"] = spec.rbm.bias_learning_rate;
  out["momentum"] = spec.rbm.momentum;
  out["cost"] = spec.rbm.weight_cost;
  out["c"] = spec.metric.c;
  out["tolerance"] = spec.metric.tolerance;
  out["max_iterations"] = spec.metric.max_iterations;
  out["max_triplets"] = spec.triplets.max_triplets;
  out["min_phase_segments"] = spec.min_phase_segments;
  out["feature_set"] = feature_set_name(spec.feature_set);
  out["triplet_rule"] = triplet_rule_name(spec.triplet_rule);
  out["prior"] = weight_prior_name(spec.prior);
  out["rbm_inputs"] = spec.rbm_inputs;
  out["inner_folds"] = spec.inner_folds;
  return out;
}

Json per_gesture_json(const ConfigurationResult& result) {
  Json out = Json::object();
  for (size_t g = 0; g < result.label_names.size(); ++g) {
    const Tally& segments = result.per_gesture[g];
    const Tally& takes = result.per_gesture_takes[g];
    Json& gesture = out[json_safe_utf8(result.label_names[g])];
    gesture["segments"] = segments.count;
    gesture["correct"] = segments.correct;
    gesture["accuracy"] = segments.accuracy();
    gesture["takes"] = takes.count;
    gesture["takes_correct"] = takes.correct;
    gesture["take_vote_accuracy"] = takes.accuracy();
  }
  return out;
}

Json confusion_json(const ConfigurationResult& result) {
  std::vector<std::string> columns = result.label_names;
  columns.push_back("(none)");
  Json out;
  out["labels"] = text_array(result.label_names);
  out["columns"] = text_array(columns);
  out["counts"] = Json::array();
  for (const std::vector<std::int64_t>& row : result.confusion) out["counts"].push_back(row);
  return out;
}

Json metric_choices_json(const ConfigurationResult& result) {
  Json out = Json::array();
  for (const ConfigurationResult::MetricChoice& choice : result.metric_choices) {
    Json one;
    one["fold"] = choice.fold;
    one["phase"] = phase_name(choice.phase);
    one["c"] = choice.c;
    one["k"] = choice.targets;
    out.push_back(std::move(one));
  }
  return out;
}

Json configuration_object(const ConfigurationResult& result) {
  Json out;
  out["name"] = text(result.name);
  out["feature_set"] = feature_set_name(result.spec.feature_set);
  out["scheme"] = scheme_name(result.spec.scheme);
  out["use_rbm"] = result.spec.use_rbm;
  out["learn_weights"] = result.spec.learn_weights;
  out["spec"] = text(result.spec.to_string());
  out["protocol"] = protocol_name(result.protocol);
  out["folds"] = result.folds;
  out["seed"] = result.seed;
  out["match_hand"] = result.match_hand;
  out["group_pattern"] = text(result.group_pattern);
  out["metric_choices"] = metric_choices_json(result);
  out["dataset_sha256"] = text(result.dataset_sha256);
  out["segments"] = result.segments.count;
  out["correct"] = result.segments.correct;
  out["accuracy"] = result.segments.accuracy();
  out["unestimated"] = result.unestimated;
  out["takes"] = result.takes.count;
  out["takes_correct"] = result.takes.correct;
  out["take_vote_accuracy"] = result.takes.accuracy();
  out["per_gesture"] = per_gesture_json(result);
  out["per_phase"] = Json::object();
  for (const auto& [phase, tally] : result.per_phase) {
    out["per_phase"][phase_name(phase)] = tally_json(tally);
  }
  out["confusion"] = confusion_json(result);
  Json& timing = out["timing"];
  timing["wall_seconds"] = result.wall_seconds;
  timing["train_seconds_sum"] = result.train_seconds_sum;
  timing["train_seconds_max"] = result.train_seconds_max;
  timing["train_cpu_seconds_sum"] = result.train_cpu_seconds_sum;
  return out;
}

Json grid_json(const GridResult& grid) {
  Json out;
  out["axis"] = grid_axis_name(grid.axis);
  out["configuration"] = text(grid.configuration);
  out["points"] = Json::array();
  for (size_t i = 0; i < grid.results.size(); ++i) {
    const ConfigurationResult& r = grid.results[i];
    Json point;
    point["value"] = grid.values[i];
    point["name"] = text(r.name);
    point["accuracy"] = r.segments.accuracy();
    point["take_vote_accuracy"] = r.takes.accuracy();
    point["wall_seconds"] = r.wall_seconds;
    out["points"].push_back(std::move(point));
  }
  return out;
}

Json data_json(const EvaluationReport& report) {
  Json out;
  out["store"] = text(report.store);
  out["sets"] = Json::array();
  for (const DataSummary& set : report.data) {
    Json one;
    one["name"] = text(set.name);
    one["segments"] = set.segments;
    one["takes"] = set.takes;
    one["gestures"] = text_array(set.label_names);
    one["per_phase"] = Json::object();
    for (const auto& [phase, count] : set.per_phase) one["per_phase"][phase_name(phase)] = count;
    one["sha256"] = text(set.sha256);
    out["sets"].push_back(std::move(one));
  }
  return out;
}

std::string percent(double rate) {
  char text[16];
  std::snprintf(text, sizeof(text), "%.1f%%", 100.0 * rate);
  return text;
}

std::string fixed(double value, int decimals) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.*f", decimals, value);
  return text;
}

std::string pad(std::string text, size_t width) {
  if (text.size() < width) text += std::string(width - text.size(), ' ');
  return text;
}

std::string pad_left(std::string text, size_t width) {
  if (text.size() < width) text.insert(0, width - text.size(), ' ');
  return text;
}

// Row-normalized rate of confusion[truth][column]; negative if the row is empty.
double confusion_rate(const ConfigurationResult& result, size_t truth, size_t column) {
  std::int64_t total = 0;
  for (std::int64_t count : result.confusion[truth]) total += count;
  if (total == 0) return -1.0;
  return static_cast<double>(result.confusion[truth][column]) / static_cast<double>(total);
}

bool same_labels(const ConfigurationResult& a, const ConfigurationResult* b) {
  return b != nullptr && a.label_names == b->label_names &&
         a.confusion.size() == b->confusion.size();
}

std::string grid_value_text(double value) {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out << value;
  return out.str();
}

}  // namespace

std::string configuration_json(const ConfigurationResult& result) {
  return dump(configuration_object(result));
}

std::string report_json(const EvaluationReport& report) {
  Json out;
  out["protocol"] = protocol_name(report.protocol);
  out["configurations"] = Json::array();
  for (const ConfigurationResult& r : report.configurations) {
    out["configurations"].push_back(configuration_object(r));
  }
  if (report.grid.has_value()) out["grid"] = grid_json(*report.grid);
  Json& settings = out["settings"];
  settings["protocol"] = protocol_name(report.protocol);
  settings["folds"] = report.folds;
  settings["threads"] = report.threads;
  settings["seed"] = report.seed;
  settings["match_hand"] = report.match_hand;
  settings["training"] = spec_settings_json(report.base);
  out["data"] = data_json(report);
  return dump(out) + "\n";
}

std::string confusion_text(const ConfigurationResult& primary,
                           const ConfigurationResult* secondary) {
  const bool both = same_labels(primary, secondary);
  const size_t labels = primary.label_names.size();
  bool any_unestimated = primary.unestimated > 0 || (both && secondary->unestimated > 0);
  const size_t columns = labels + (any_unestimated ? 1 : 0);
  size_t name_width = 8;
  for (const std::string& name : primary.label_names)
    name_width = std::max(name_width, name.size() + 4);
  const size_t cell = both ? 13 : 7;
  std::ostringstream out;
  out << pad("true \\ est.", name_width);
  for (size_t c = 0; c < columns; ++c) {
    out << pad_left(c < labels ? std::to_string(c + 1) : "none", cell);
  }
  out << "\n";
  for (size_t t = 0; t < labels; ++t) {
    out << pad(std::to_string(t + 1) + " " + primary.label_names[t], name_width);
    for (size_t c = 0; c < columns; ++c) {
      const double rate = confusion_rate(primary, t, c);
      std::string text = rate < 0 ? "-" : fixed(rate, 2);
      if (both) {
        const double other = confusion_rate(*secondary, t, c);
        text += " (" + (other < 0 ? std::string("-") : fixed(other, 2)) + ")";
      }
      out << pad_left(text, cell);
    }
    out << "\n";
  }
  return out.str();
}

std::string report_text(const EvaluationReport& report) {
  std::ostringstream out;
  out << "store " << report.store << ", protocol " << protocol_name(report.protocol);
  if (report.protocol == Protocol::kTakeFolds) out << " (" << report.folds << " folds of takes)";
  out << ", seed " << report.seed << ", " << report.threads << " threads"
      << (report.match_hand ? ", matching the same hand only" : "") << "\n";
  for (const DataSummary& set : report.data) {
    out << "data " << set.name << ": " << set.segments << " segments of " << set.takes << " takes, "
        << set.label_names.size() << " gestures (";
    bool first = true;
    for (const auto& [phase, count] : set.per_phase) {
      out << (first ? "" : ", ") << phase_name(phase) << " " << count;
      first = false;
    }
    out << ")\n";
  }
  const ModelSpec& base = report.base;
  out << "training: hidden " << base.rbm.hidden << ", epochs " << base.rbm.epochs << ", batch "
      << base.rbm.batch_size << ", lr1 " << base.rbm.weight_learning_rate << ", lr2 "
      << base.rbm.bias_learning_rate << ", momentum " << base.rbm.momentum << ", cost "
      << base.rbm.weight_cost << ", C " << base.metric.c << ", max triplets "
      << base.triplets.max_triplets << "\n\n";

  const auto& configs = report.configurations;
  if (!configs.empty()) {
    out << pad("configuration", 21) << pad("data", 22) << pad_left("folds", 7)
        << pad_left("segments", 10) << pad_left("accuracy", 10) << pad_left("takes", 7)
        << pad_left("take vote", 11) << pad_left("wall s", 9) << pad_left("train cpu s/fold", 18)
        << "\n";
    for (const ConfigurationResult& r : configs) {
      const std::string data =
          std::string(scheme_name(r.spec.scheme)) + "/" + feature_set_name(r.spec.feature_set);
      out << pad(r.name, 21) << pad(data, 22) << pad_left(std::to_string(r.folds), 7)
          << pad_left(std::to_string(r.segments.count), 10)
          << pad_left(percent(r.segments.accuracy()), 10)
          << pad_left(std::to_string(r.takes.count), 7) << pad_left(percent(r.takes.accuracy()), 11)
          << pad_left(fixed(r.wall_seconds, 1), 9)
          << pad_left(fixed(r.folds ? r.train_cpu_seconds_sum / r.folds : 0.0, 3), 18) << "\n";
    }

    std::vector<std::string> gestures;
    for (const ConfigurationResult& r : configs) {
      for (const std::string& g : r.label_names) {
        if (std::find(gestures.begin(), gestures.end(), g) == gestures.end()) gestures.push_back(g);
      }
    }
    std::sort(gestures.begin(), gestures.end());
    size_t width = 10;
    for (const std::string& g : gestures) width = std::max(width, g.size() + 2);
    out << "\naccuracy per gesture: segments / take vote\n" << pad("gesture", width);
    for (const ConfigurationResult& r : configs) out << pad_left(r.name, 16);
    out << "\n";
    for (const std::string& g : gestures) {
      out << pad(g, width);
      for (const ConfigurationResult& r : configs) {
        const auto it = std::find(r.label_names.begin(), r.label_names.end(), g);
        if (it == r.label_names.end()) {
          out << pad_left("-", 16);
          continue;
        }
        const auto i = static_cast<size_t>(it - r.label_names.begin());
        out << pad_left(percent(r.per_gesture[i].accuracy()) + " / " +
                            percent(r.per_gesture_takes[i].accuracy()),
                        16);
      }
      out << "\n";
    }

    std::vector<Phase> phases;
    for (const ConfigurationResult& r : configs) {
      for (const auto& [phase, tally] : r.per_phase) {
        if (std::find(phases.begin(), phases.end(), phase) == phases.end()) phases.push_back(phase);
      }
    }
    std::sort(phases.begin(), phases.end());
    out << "\naccuracy per phase (segments)\n" << pad("phase", width);
    for (const ConfigurationResult& r : configs) out << pad_left(r.name, 16);
    out << "\n";
    for (Phase phase : phases) {
      out << pad(phase_name(phase), width);
      for (const ConfigurationResult& r : configs) {
        const auto it = r.per_phase.find(phase);
        out << pad_left(it == r.per_phase.end() ? "-"
                                                : percent(it->second.accuracy()) + " of " +
                                                      std::to_string(it->second.count),
                        16);
      }
      out << "\n";
    }

    const ConfigurationResult& primary = configs.front();
    const ConfigurationResult* secondary = configs.size() > 1 ? &configs[1] : nullptr;
    out << "\nconfusion matrix of " << primary.name;
    if (same_labels(primary, secondary)) out << " (" << secondary->name << " in parentheses)";
    out << ": rows = true gesture, columns = estimated, row-normalized rates\n"
        << confusion_text(primary, secondary);
  }
  if (report.grid.has_value()) out << "\n" << grid_text(*report.grid);
  return out.str();
}

std::string confusion_svg(const ConfigurationResult& primary, const ConfigurationResult* secondary,
                          const std::string& title) {
  const bool both = same_labels(primary, secondary);
  const size_t labels = primary.label_names.size();
  size_t longest = 4;
  for (const std::string& name : primary.label_names) longest = std::max(longest, name.size());
  const double cell_w = both ? 92 : 60, cell_h = 40;
  const double left = 20 + 7.0 * static_cast<double>(longest);
  const double top = 60 + 5.5 * static_cast<double>(longest);
  const double width = left + cell_w * static_cast<double>(labels) + 30;
  const double height = top + cell_h * static_cast<double>(labels) + 50;
  std::ostringstream svg = svg_writer::document_stream();
  svg_writer::open(svg, width, height, 12);
  svg_writer::white_background(svg);
  svg << "<text x=\"" << width / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">"
      << svg_writer::escape(title) << "</text>\n";
  for (size_t c = 0; c < labels; ++c) {
    const double x = left + cell_w * (static_cast<double>(c) + 0.5);
    svg << "<text class=\"column\" x=\"" << x << "\" y=\"" << top - 8
        << "\" transform=\"rotate(-45 " << x << " " << top - 8 << ")\">"
        << svg_writer::escape(primary.label_names[c]) << "</text>\n";
  }
  for (size_t t = 0; t < labels; ++t) {
    const double y = top + cell_h * static_cast<double>(t);
    svg << "<text class=\"row\" x=\"" << left - 8 << "\" y=\"" << y + cell_h / 2 + 4
        << "\" text-anchor=\"end\">" << svg_writer::escape(primary.label_names[t]) << "</text>\n";
    for (size_t c = 0; c < labels; ++c) {
      const double rate = confusion_rate(primary, t, c);
      const double shade = rate < 0 ? 0 : rate;
      const int red = static_cast<int>(std::lround(255 - 222 * shade));
      const int green = static_cast<int>(std::lround(255 - 153 * shade));
      const int blue = static_cast<int>(std::lround(255 - 75 * shade));
      const double x = left + cell_w * static_cast<double>(c);
      std::string text = rate < 0 ? "-" : fixed(rate, 2);
      if (both) {
        const double other = confusion_rate(*secondary, t, c);
        text += " (" + (other < 0 ? std::string("-") : fixed(other, 2)) + ")";
      }
      svg << "<rect class=\"cell\" data-true=\"" << svg_writer::escape(primary.label_names[t])
          << "\" data-estimated=\"" << svg_writer::escape(primary.label_names[c])
          << "\" data-rate=\"" << (rate < 0 ? 0.0 : rate) << "\" x=\"" << x << "\" y=\"" << y
          << "\" width=\"" << cell_w << "\" height=\"" << cell_h << "\" fill=\"rgb(" << red << ","
          << green << "," << blue << ")\" stroke=\"#999\"/>\n"
          << "<text x=\"" << x + cell_w / 2 << "\" y=\"" << y + cell_h / 2 + 4
          << "\" text-anchor=\"middle\" fill=\"" << (shade > 0.55 ? "white" : "black") << "\">"
          << text << "</text>\n";
    }
  }
  svg << "<text x=\"" << left << "\" y=\"" << height - 18
      << "\" font-size=\"11\">rows: true gesture; "
      << "columns: estimated; " << svg_writer::escape(primary.name)
      << (both ? " (" + svg_writer::escape(secondary->name) + " in parentheses)" : std::string())
      << "; " << protocol_name(primary.protocol) << ", " << primary.segments.count
      << " segments</text>\n";
  svg_writer::close(svg);
  return svg.str();
}

std::string grid_text(const GridResult& grid) {
  std::ostringstream out;
  out << "grid: " << grid.configuration << " against " << grid_axis_name(grid.axis) << "\n"
      << pad(grid_axis_name(grid.axis), 12) << pad_left("accuracy", 10) << pad_left("take vote", 11)
      << pad_left("wall s", 9) << "\n";
  for (size_t i = 0; i < grid.results.size(); ++i) {
    const ConfigurationResult& r = grid.results[i];
    out << pad(grid_value_text(grid.values[i]), 12) << pad_left(percent(r.segments.accuracy()), 10)
        << pad_left(percent(r.takes.accuracy()), 11) << pad_left(fixed(r.wall_seconds, 1), 9)
        << "\n";
  }
  return out.str();
}

std::string grid_svg(const GridResult& grid,
                     const std::vector<std::pair<std::string, double>>& references,
                     const std::string& title) {
  const double width = 640, height = 400, left = 70, right = 150, top = 50, bottom = 60;
  const double plot_w = width - left - right, plot_h = height - top - bottom;
  const size_t n = grid.results.size();
  auto x_of = [&](size_t i) {
    return left +
           (n <= 1 ? plot_w / 2 : plot_w * static_cast<double>(i) / static_cast<double>(n - 1));
  };
  auto y_of = [&](double rate) { return top + plot_h * (1.0 - std::clamp(rate, 0.0, 1.0)); };
  std::ostringstream svg = svg_writer::document_stream();
  svg_writer::open(svg, width, height, 12);
  svg_writer::white_background(svg);
  svg << "<text x=\"" << width / 2 << "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">"
      << svg_writer::escape(title) << "</text>\n";
  for (int tick = 0; tick <= 10; ++tick) {
    const double y = y_of(tick / 10.0);
    svg << "<line x1=\"" << left << "\" x2=\"" << left + plot_w << "\" y1=\"" << y << "\" y2=\""
        << y << "\" stroke=\"#e0e0e0\"/>\n"
        << "<text x=\"" << left - 8 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">" << tick * 10
        << "%</text>\n";
  }
  for (size_t i = 0; i < n; ++i) {
    svg << "<text x=\"" << x_of(i) << "\" y=\"" << top + plot_h + 20 << "\" text-anchor=\"middle\">"
        << grid_value_text(grid.values[i]) << "</text>\n";
  }
  svg << "<text x=\"" << left + plot_w / 2 << "\" y=\"" << height - 16
      << "\" text-anchor=\"middle\">" << grid_axis_name(grid.axis)
      << (grid.axis == GridAxis::kHidden ? " (RBM hidden units)" : "") << "</text>\n"
      << "<text x=\"18\" y=\"" << top + plot_h / 2
      << "\" text-anchor=\"middle\" transform=\"rotate(-90 18 " << top + plot_h / 2
      << ")\">correct estimation rate</text>\n";
  auto series = [&](const char* cls, const char* colour, const char* dash, bool takes) {
    svg << "<polyline class=\"" << cls << "\" fill=\"none\" stroke=\"" << colour
        << "\" stroke-width=\"2\"" << dash << " points=\"";
    for (size_t i = 0; i < n; ++i) {
      const ConfigurationResult& r = grid.results[i];
      svg << (i ? " " : "") << x_of(i) << ","
          << y_of(takes ? r.takes.accuracy() : r.segments.accuracy());
    }
    svg << "\"/>\n";
    for (size_t i = 0; i < n; ++i) {
      const ConfigurationResult& r = grid.results[i];
      const double rate = takes ? r.takes.accuracy() : r.segments.accuracy();
      svg << "<circle class=\"" << cls << "\" data-value=\"" << grid.values[i] << "\" data-rate=\""
          << rate << "\" cx=\"" << x_of(i) << "\" cy=\"" << y_of(rate) << "\" r=\"3.5\" fill=\""
          << colour << "\"/>\n";
      if (!takes) {
        svg << "<text x=\"" << x_of(i) << "\" y=\"" << y_of(rate) - 8
            << "\" text-anchor=\"middle\" font-size=\"10\">" << fixed(100 * rate, 1) << "</text>\n";
      }
    }
  };
  series("accuracy", "#1f5fa8", "", false);
  series("take-vote", "#d9822b", " stroke-dasharray=\"6 4\"", true);
  double legend_y = top + 10;
  auto legend = [&](const char* colour, const char* dash, const std::string& label) {
    svg << "<line x1=\"" << left + plot_w + 12 << "\" x2=\"" << left + plot_w + 36 << "\" y1=\""
        << legend_y << "\" y2=\"" << legend_y << "\" stroke=\"" << colour << "\" stroke-width=\"2\""
        << dash << "/>\n<text x=\"" << left + plot_w + 40 << "\" y=\"" << legend_y + 4 << "\">"
        << svg_writer::escape(label) << "</text>\n";
    legend_y += 20;
  };
  legend("#1f5fa8", "", "segments");
  legend("#d9822b", " stroke-dasharray=\"6 4\"", "take vote");
  for (const auto& [name, rate] : references) {
    const double y = y_of(rate);
    svg << "<line class=\"reference\" data-rate=\"" << rate << "\" x1=\"" << left << "\" x2=\""
        << left + plot_w << "\" y1=\"" << y << "\" y2=\"" << y
        << "\" stroke=\"#777\" stroke-dasharray=\"2 3\"/>\n";
    legend("#777", " stroke-dasharray=\"2 3\"", name + " " + percent(rate));
  }
  svg << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << plot_w << "\" height=\""
      << plot_h << "\" fill=\"none\" stroke=\"#333\"/>\n";
  svg_writer::close(svg);
  return svg.str();
}

std::string estimates_tsv(const EvaluationData& data, const ConfigurationResult& result) {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out << "configuration\tsegment_id\ttake_id\tphase\ttrue\testimated\tneighbour_id\tdistance\n";
  const size_t rows = std::min({static_cast<size_t>(data.rows()), result.estimated.size(),
                                result.neighbour.size(), result.distance.size()});
  for (size_t r = 0; r < rows; ++r) {
    const int estimate = result.estimated[r];
    const bool known = estimate >= 0 && estimate < static_cast<int>(data.label_names.size());
    out << result.name << "\t" << data.segment_ids[r] << "\t" << data.take_ids[r] << "\t"
        << phase_name(data.phases[r]) << "\t"
        << data.label_names[static_cast<size_t>(data.labels[r])] << "\t"
        << (known ? data.label_names[static_cast<size_t>(estimate)] : "-") << "\t"
        << result.neighbour[r] << "\t" << std::setprecision(9) << result.distance[r] << "\n";
  }
  return out.str();
}

EvaluationRecord evaluation_record(const ConfigurationResult& result) {
  EvaluationRecord record;
  record.protocol = protocol_name(result.protocol);
  record.configuration = result.name;
  record.spec = result.spec.to_string();
  record.dataset_sha256 = result.dataset_sha256;
  record.segments = result.segments.count;
  record.accuracy = result.segments.accuracy();
  record.take_vote_accuracy = result.takes.accuracy();
  record.result_json = configuration_json(result);
  return record;
}

}  // namespace motiondb
