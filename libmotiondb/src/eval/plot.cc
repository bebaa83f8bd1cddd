#include "motiondb/eval/plot.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "svg_writer.h"

namespace motiondb {

std::string segmentation_svg(const WristSignals& signals, const std::vector<Segment>& segments,
                             double frame_time, const std::string& title) {
  constexpr double kWidth = 1000, kHeight = 360, kLeft = 60, kRight = 60, kTop = 40, kBottom = 40;
  constexpr double kMinLabelledBandWidth = 18;  // px: "P1" at font-size 11 plus a margin
  const int n = static_cast<int>(signals.distance.size());
  const double plot_w = kWidth - kLeft - kRight;
  const double plot_h = kHeight - kTop - kBottom;
  const double max_d = std::max(
      1e-9, n > 0 ? *std::max_element(signals.distance.begin(), signals.distance.end()) : 1.0);
  const double max_u =
      std::max(1e-9, n > 0 ? *std::max_element(signals.speed.begin(), signals.speed.end()) : 1.0);
  auto x_of = [&](double frame) { return kLeft + plot_w * frame / std::max(1, n - 1); };
  auto y_of = [&](double value, double max) { return kTop + plot_h * (1.0 - value / max); };

  std::ostringstream svg = svg_writer::document_stream();
  svg << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  svg_writer::open(svg, kWidth, kHeight, 11);
  svg << "<title>" << svg_writer::escape(title) << "</title>\n";
  svg_writer::white_background(svg);
  for (const Segment& s : segments) {
    const double x0 = x_of(s.first_frame);
    const double x1 = x_of(s.last_frame + 1 <= n - 1 ? s.last_frame + 1 : n - 1);
    svg << "<rect class=\"band\" data-phase=\"" << phase_name(s.phase) << "\" data-first=\""
        << s.first_frame << "\" data-last=\"" << s.last_frame << "\" x=\"" << x0 << "\" y=\""
        << kTop << "\" width=\"" << std::max(0.5, x1 - x0) << "\" height=\"" << plot_h
        << "\" fill=\"" << svg_writer::phase_colour(s.phase) << "\"><title>" << phase_name(s.phase)
        << " frames " << s.first_frame << "-" << s.last_frame << "</title></rect>\n";
    // A label only where it fits: on long takes most bands are narrower than "P1".
    if (x1 - x0 >= kMinLabelledBandWidth) {
      svg << "<text class=\"phase\" x=\"" << (x0 + x1) / 2 << "\" y=\"" << kTop - 6
          << "\" text-anchor=\"middle\" fill=\"#555\">" << phase_name(s.phase) << "</text>\n";
    }
  }
  auto polyline = [&](const std::vector<double>& values, double max, const char* cls,
                      const char* colour) {
    svg << "<polyline class=\"" << cls << "\" fill=\"none\" stroke=\"" << colour
        << "\" stroke-width=\"1.5\" points=\"";
    for (int t = 0; t < n; ++t) svg << x_of(t) << ',' << y_of(values[t], max) << ' ';
    svg << "\"/>\n";
  };
  polyline(signals.speed, max_u, "speed", "#d62728");
  polyline(signals.distance, max_d, "distance", "#1f77b4");
  // Axes and legend.
  svg << "<line x1=\"" << kLeft << "\" y1=\"" << kTop + plot_h << "\" x2=\"" << kLeft + plot_w
      << "\" y2=\"" << kTop + plot_h << "\" stroke=\"black\"/>\n";
  const double seconds = std::max(0, n - 1) * frame_time;
  for (int i = 0; i <= 5; ++i) {
    const double t = seconds * i / 5.0;
    char label[32];
    std::snprintf(label, sizeof(label), "%.2f s", t);
    svg << "<text x=\"" << kLeft + plot_w * i / 5.0 << "\" y=\"" << kTop + plot_h + 16
        << "\" text-anchor=\"middle\">" << label << "</text>\n";
  }
  char axis[96];
  std::snprintf(axis, sizeof(axis), "speed u (max %.2f arm/s)", max_u);
  svg << "<text x=\"" << kLeft << "\" y=\"" << kHeight - 6 << "\" fill=\"#d62728\">" << axis
      << "</text>\n";
  std::snprintf(axis, sizeof(axis), "distance d (max %.2f arm)", max_d);
  svg << "<text x=\"" << kLeft + 260 << "\" y=\"" << kHeight - 6 << "\" fill=\"#1f77b4\">" << axis
      << "</text>\n";
  svg << "<text x=\"" << kLeft << "\" y=\"16\" font-size=\"13\">" << svg_writer::escape(title)
      << "</text>\n";
  svg_writer::close(svg);
  return svg.str();
}

}  // namespace motiondb
