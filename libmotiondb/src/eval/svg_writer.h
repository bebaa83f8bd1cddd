// Private to libmotiondb: the one SVG writer behind plot.cc (segmentation plots), plot_fingers.cc,
// plot_hands.cc and evaluation_report.cc (confusion matrices, grid curves) — the document frame
// every plot shares, the escaping of text and the phase colours, so that every SVG the library
// writes is well-formed XML alike.
#ifndef MOTIONDB_SRC_SVG_WRITER_H_
#define MOTIONDB_SRC_SVG_WRITER_H_

#include <ostream>
#include <sstream>
#include <string>
#include <string_view>

#include "motiondb/segmentation.h"

namespace motiondb::svg_writer {

// `text` for element content or a quoted attribute value: & < > " as entities; control bytes
// other than tab, which XML 1.0 does not allow, as '?'.
std::string escape(std::string_view text);

// A stream for one document: the classic locale (a '.' decimal point whatever the global locale)
// and 6 significant digits, the precision every plot is written with.
std::ostringstream document_stream();

// The opening <svg> element: width x height pixels, viewBox at the origin, sans-serif text at
// `font_size` pixels. The caller writes the content and close().
void open(std::ostream& out, double width, double height, int font_size);
// A white rectangle under the whole drawing.
void white_background(std::ostream& out);
void close(std::ostream& out);

// The fill of a phase's band (P1..P5 warm to cool, P3 grey; motion and hold for Jörg's scheme).
const char* phase_colour(Phase phase);

// A coordinate rounded to 0.1 px, for long polylines: a tenth of a pixel is below what any
// renderer shows and keeps a point to a few characters.
double px(double coordinate);

}  // namespace motiondb::svg_writer

#endif  // MOTIONDB_SRC_SVG_WRITER_H_
