// Private to libmotiondb: the one SVG writer behind plot.cc (segmentation plots) and
// evaluation_report.cc (confusion matrices, grid curves) — the document frame every plot shares
// and the escaping of text, so that every SVG the library writes is well-formed XML alike.
#ifndef MOTIONDB_SRC_SVG_WRITER_H_
#define MOTIONDB_SRC_SVG_WRITER_H_

#include <ostream>
#include <sstream>
#include <string>
#include <string_view>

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

}  // namespace motiondb::svg_writer

#endif  // MOTIONDB_SRC_SVG_WRITER_H_
