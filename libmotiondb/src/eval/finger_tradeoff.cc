// The synthesis sweep of the finger protocol and its picture: error against liveliness for every
// method, baseline and synthesis setting, with the mean pose and the captured motion marked and the
// Pareto front (no other point both more accurate and closer to liveliness 1) drawn through.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "motiondb/eval/finger_evaluation.h"
#include "svg_writer.h"

namespace motiondb {

namespace {

// One setting of the sweep: re-centring with anchor weight `beta` and a single centre.
SynthesisOptions sweep_setting(const SynthesisOptions& base, double beta, double gain,
                               double match_speed) {
  SynthesisOptions o = base;
  o.anchor_weight = beta;
  o.anchor_confidence = 0;
  o.pose_average = 1;
  o.motion_gain = gain;
  o.match_speed = match_speed;
  return o;
}

}  // namespace

std::vector<SynthesisSetting> synthesis_sweep(const SynthesisOptions& base) {
  std::vector<SynthesisSetting> out;
  char name[64];
  for (const double beta : {0.0, 0.3, 0.5, 0.6, 0.7, 0.8, 1.0}) {
    for (const double gain : {0.0, 1.0, 1.3}) {
      std::snprintf(name, sizeof(name), "anchor %.1f, gain %.1f", beta, gain);
      out.push_back({name, sweep_setting(base, beta, gain, 0)});
    }
    for (const double speed : {0.9, 1.0, 1.2}) {
      std::snprintf(name, sizeof(name), "anchor %.1f, match speed %.1f", beta, speed);
      out.push_back({name, sweep_setting(base, beta, 1, speed)});
    }
  }
  return out;
}

namespace {

struct Point {
  double liveliness;
  double error;
  std::string label;
  std::string kind;  // method, baseline, bound, setting, reference
};

// Point a dominates b when it is at least as accurate and at least as close to liveliness 1, and
// better in one of the two.
bool dominates(const Point& a, const Point& b) {
  const double da = std::abs(a.liveliness - 1), db = std::abs(b.liveliness - 1);
  return a.error <= b.error && da <= db && (a.error < b.error || da < db);
}

}  // namespace

std::vector<int> pareto_front(const std::vector<std::pair<double, double>>& liveliness_error) {
  std::vector<int> front;
  for (size_t i = 0; i < liveliness_error.size(); ++i) {
    const Point a{liveliness_error[i].first, liveliness_error[i].second, "", ""};
    bool dominated = false;
    for (size_t j = 0; j < liveliness_error.size() && !dominated; ++j) {
      const Point b{liveliness_error[j].first, liveliness_error[j].second, "", ""};
      dominated = j != i && dominates(b, a);
    }
    if (!dominated) front.push_back(static_cast<int>(i));
  }
  std::sort(front.begin(), front.end(),
            [&](int a, int b) { return liveliness_error[a].first < liveliness_error[b].first; });
  return front;
}

namespace {

// The picture's geometry: liveliness 0..live_max across, error 0..error_max up.
struct Axes {
  double live_max = 1.5, error_max = 1;
  double width = 760, height = 520, left = 70, right = 240, top = 40, bottom = 60;
  double plot_w() const { return width - left - right; }
  double plot_h() const { return height - top - bottom; }
  double x(double live) const { return left + plot_w() * std::min(live, live_max) / live_max; }
  double y(double error) const { return top + plot_h() * (1 - error / error_max); }
};

// Every result and sweep setting but the mean pose (drawn as a reference); sets *mean_pose to the
// mean pose's error, -1 if it was not run.
std::vector<Point> tradeoff_points(const FingerEvaluationReport& report, double* mean_pose) {
  std::vector<Point> points;
  for (const FingerMethodResult& r : report.results) {
    if (r.name == "mean-pose") continue;  // drawn as the reference below
    points.push_back({r.metrics.liveliness, r.metrics.error_mean_deg, r.name, r.kind});
  }
  for (const FingerMethodResult& r : report.sweep) {
    points.push_back({r.metrics.liveliness, r.metrics.error_mean_deg, r.name, "setting"});
  }
  *mean_pose = -1;
  for (const FingerMethodResult& r : report.results) {
    if (r.name == "mean-pose") *mean_pose = r.metrics.error_mean_deg;
  }
  return points;
}

// Axes: liveliness 0..max(1.5, largest shown up to 3); error 0..max error (+10%).
Axes fit_axes(const std::vector<Point>& points, double mean_pose) {
  Axes axes;
  axes.error_max = mean_pose > 0 ? mean_pose : 1;
  for (const Point& p : points) {
    axes.live_max = std::max(axes.live_max, std::min(p.liveliness, 3.0));
    axes.error_max = std::max(axes.error_max, p.error);
  }
  axes.error_max *= 1.1;
  return axes;
}

// The title, the target band, the axes with their ticks and names.
void draw_frame(std::ostream& out, const Axes& a, const std::string& take, double mean_pose) {
  out << "<text x=\"" << a.left << "\" y=\"22\" font-size=\"14\">"
      << svg_writer::escape("finger error against liveliness: " + take) << "</text>\n";
  // The target band: liveliness 0.8-1.25, error at most the mean pose's.
  if (mean_pose > 0) {
    out << "<rect class=\"target\" x=\"" << a.x(0.8) << "\" y=\"" << a.y(mean_pose) << "\" width=\""
        << a.x(1.25) - a.x(0.8) << "\" height=\"" << a.y(0) - a.y(mean_pose)
        << "\" fill=\"#e8f5e9\"><title>target: liveliness 0.8-1.25, error at most the mean "
           "pose's</title></rect>\n";
  }
  out << "<line class=\"axis\" x1=\"" << a.left << "\" y1=\"" << a.y(0) << "\" x2=\""
      << a.left + a.plot_w() << "\" y2=\"" << a.y(0) << "\" stroke=\"black\"/>\n";
  out << "<line class=\"axis\" x1=\"" << a.left << "\" y1=\"" << a.top << "\" x2=\"" << a.left
      << "\" y2=\"" << a.y(0) << "\" stroke=\"black\"/>\n";
  for (double t = 0; t <= a.live_max + 1e-9; t += 0.25) {
    out << "<text class=\"tick\" x=\"" << a.x(t) << "\" y=\"" << a.y(0) + 16
        << "\" text-anchor=\"middle\">" << t << "</text>\n";
  }
  const double step = a.error_max > 20 ? 5 : 2;
  for (double e = 0; e <= a.error_max; e += step) {
    out << "<text class=\"tick\" x=\"" << a.left - 6 << "\" y=\"" << a.y(e) + 4
        << "\" text-anchor=\"end\">" << e << "</text>\n";
  }
  out << "<text x=\"" << a.left + a.plot_w() / 2 << "\" y=\"" << a.height - 18
      << "\" text-anchor=\"middle\">liveliness (output finger speed / captured; 1 = "
         "captured)</text>\n";
  out << "<text x=\"18\" y=\"" << a.top + a.plot_h() / 2 << "\" transform=\"rotate(-90 18 "
      << a.top + a.plot_h() / 2
      << ")\" text-anchor=\"middle\">mean finger-joint error (degrees)</text>\n";
}

// The front of what can be had: the bounds choose with the captured fingers, so they are left
// out of it.
void draw_front(std::ostream& out, const Axes& a, const std::vector<Point>& points) {
  std::vector<std::pair<double, double>> coordinates;
  std::vector<int> reachable;
  for (size_t i = 0; i < points.size(); ++i) {
    if (points[i].kind == "bound") continue;
    coordinates.emplace_back(points[i].liveliness, points[i].error);
    reachable.push_back(static_cast<int>(i));
  }
  const std::vector<int> front = pareto_front(coordinates);
  out << "<polyline class=\"front\" fill=\"none\" stroke=\"#1565c0\" stroke-dasharray=\"4 3\" "
         "points=\"";
  for (const int f : front) {
    const Point& p = points[static_cast<size_t>(reachable[static_cast<size_t>(f)])];
    out << a.x(p.liveliness) << "," << a.y(p.error) << " ";
  }
  out << "\"/>\n";
}

void draw_points(std::ostream& out, const Axes& a, const std::vector<Point>& points) {
  for (const Point& p : points) {
    const char* colour = p.kind == "setting"    ? "#90a4ae"
                         : p.kind == "bound"    ? "#2e7d32"
                         : p.kind == "baseline" ? "#c62828"
                                                : "#ef6c00";
    const double r = p.kind == "setting" ? 3 : 5;
    out << "<circle class=\"" << p.kind << "\" cx=\"" << a.x(p.liveliness) << "\" cy=\""
        << a.y(p.error) << "\" r=\"" << r << "\" fill=\"" << colour << "\"><title>"
        << svg_writer::escape(p.label) << ": error " << p.error << ", liveliness " << p.liveliness
        << "</title></circle>\n";
    if (p.kind != "setting") {
      // Right of the dot, or left of it near the right edge; a point beyond the axis says so.
      const bool beyond = p.liveliness > a.live_max;
      const bool flip = a.x(p.liveliness) > a.left + a.plot_w() - 90;
      char shown[32] = "";
      if (beyond) std::snprintf(shown, sizeof(shown), " (%.2f)", p.liveliness);
      out << "<text class=\"label\" x=\"" << a.x(p.liveliness) + (flip ? -7 : 7) << "\" y=\""
          << a.y(p.error) + 4 << "\"" << (flip ? " text-anchor=\"end\"" : "") << ">"
          << svg_writer::escape(p.label + shown) << "</text>\n";
    }
  }
}

// The mean pose and the captured motion as black squares, and the legend.
void draw_references(std::ostream& out, const Axes& a, double mean_pose) {
  if (mean_pose > 0) {
    out << "<rect class=\"reference mean-pose\" x=\"" << a.x(0) - 5 << "\" y=\""
        << a.y(mean_pose) - 5
        << "\" width=\"10\" height=\"10\" fill=\"black\"><title>mean pose: error " << mean_pose
        << ", liveliness 0</title></rect>\n";
    out << "<text class=\"label\" x=\"" << a.x(0) + 8 << "\" y=\"" << a.y(mean_pose) - 8
        << "\">mean pose</text>\n";
  }
  out << "<rect class=\"reference captured\" x=\"" << a.x(1) - 5 << "\" y=\"" << a.y(0) - 5
      << "\" width=\"10\" height=\"10\" fill=\"black\"><title>captured: error 0, liveliness "
         "1</title></rect>\n";
  out << "<text class=\"label\" x=\"" << a.x(1) + 8 << "\" y=\"" << a.y(0) - 8
      << "\">captured</text>\n";
  const double lx = a.left + a.plot_w() + 20;
  const char* legend[][2] = {{"#ef6c00", "method"},
                             {"#c62828", "baseline"},
                             {"#2e7d32", "bound (uses the capture)"},
                             {"#90a4ae", "synthesis setting (sweep)"}};
  for (int i = 0; i < 4; ++i) {
    out << "<circle cx=\"" << lx << "\" cy=\"" << a.top + 10 + 20 * i << "\" r=\"5\" fill=\""
        << legend[i][0] << "\"/><text x=\"" << lx + 10 << "\" y=\"" << a.top + 14 + 20 * i << "\">"
        << legend[i][1] << "</text>\n";
  }
  out << "<text x=\"" << lx << "\" y=\"" << a.top + 100
      << "\">dashed: Pareto front (no bounds)</text>\n<text x=\"" << lx << "\" y=\"" << a.top + 120
      << "\">green band: the target</text>\n";
}

}  // namespace

std::string finger_tradeoff_svg(const FingerEvaluationReport& report) {
  double mean_pose = -1;
  const std::vector<Point> points = tradeoff_points(report, &mean_pose);
  const Axes axes = fit_axes(points, mean_pose);
  std::ostringstream out = svg_writer::document_stream();
  svg_writer::open(out, axes.width, axes.height, 12);
  svg_writer::white_background(out);
  draw_frame(out, axes, report.take, mean_pose);
  draw_front(out, axes, points);
  draw_points(out, axes, points);
  draw_references(out, axes, mean_pose);
  svg_writer::close(out);
  return out.str();
}

}  // namespace motiondb
