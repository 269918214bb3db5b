//! A figure as a list of drawn marks in pixels, and its SVG text. The layout (plots.rs) decides
//! where everything goes; this file only writes it, so another output format would replay the
//! same marks.

use std::fmt::Write as _;

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// Black, for text, frame and ticks.
pub const BLACK: Rgb = Rgb(0, 0, 0);

/// Where a text's anchor point is along its baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchor {
    /// The text starts at the point.
    Start,
    /// The text is centred on the point.
    Middle,
    /// The text ends at the point.
    End,
}

/// One drawn thing, in pixels from the top left corner.
#[derive(Clone, Debug, PartialEq)]
pub enum Mark {
    /// A rectangle, filled and/or outlined.
    Rect {
        /// Left, top, width, height.
        xywh: [f64; 4],
        /// Fill colour, if filled.
        fill: Option<Rgb>,
        /// Outline colour and width, if outlined.
        stroke: Option<(Rgb, f64)>,
    },
    /// An open polyline.
    Line {
        /// Vertices.
        points: Vec<(f64, f64)>,
        /// Colour.
        color: Rgb,
        /// Stroke width.
        width: f64,
        /// Drawn in dashes of [`DASH`] (a reference curve) rather than solid.
        dashed: bool,
    },
    /// A closed, filled polygon without outline (a band between two curves).
    Area {
        /// Vertices, in order around it.
        points: Vec<(f64, f64)>,
        /// Fill colour.
        color: Rgb,
        /// Fill opacity, 0 to 1.
        opacity: f64,
    },
    /// A filled disc (a data point).
    Dot {
        /// Centre.
        at: (f64, f64),
        /// Radius.
        r: f64,
        /// Colour.
        color: Rgb,
    },
    /// A diagonal cross (a separated design).
    Cross {
        /// Centre.
        at: (f64, f64),
        /// Half the width.
        r: f64,
        /// Colour.
        color: Rgb,
    },
    /// A line of text; its baseline passes through `at`.
    Text {
        /// Anchor point.
        at: (f64, f64),
        /// The text.
        text: String,
        /// Font size in pixels.
        size: f64,
        /// Horizontal alignment on the anchor.
        anchor: Anchor,
        /// Turned 90° anticlockwise about the anchor (a y axis label).
        vertical: bool,
    },
}

/// Marks grouped by role (`frame`, `data`, `legend`, ...): the SVG gets one `<g class=...>`
/// per group, which is how readers and tests tell the legend from the data.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Width and height in pixels.
    pub size: (u32, u32),
    /// Groups in drawing order.
    pub groups: Vec<(&'static str, Vec<Mark>)>,
}

/// Stroke width of a cross.
pub const CROSS_STROKE: f64 = 2.0;

/// Dash pattern of a dashed line: pixels on, pixels off.
pub const DASH: (f64, f64) = (8.0, 5.0);

/// Font stack of every text: DejaVu Sans first, the font the layout's widths assume.
const FONT: &str = "DejaVu Sans, Verdana, Arial, Helvetica, sans-serif";

impl Scene {
    /// The scene as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let (w, h) = self.size;
        let mut s = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" \
             viewBox=\"0 0 {w} {h}\" font-family=\"{FONT}\">\n\
             <rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" fill=\"#ffffff\"/>\n"
        );
        for (class, marks) in &self.groups {
            let _ = writeln!(s, "<g class=\"{class}\">");
            for m in marks {
                s.push_str(&svg_mark(m));
                s.push('\n');
            }
            s.push_str("</g>\n");
        }
        s.push_str("</svg>\n");
        s
    }
}

/// A `points` attribute: `x,y` pairs to a tenth of a pixel.
fn points_text(points: &[(f64, f64)]) -> String {
    let pairs: Vec<String> = points
        .iter()
        .map(|(x, y)| format!("{x:.1},{y:.1}"))
        .collect();
    pairs.join(" ")
}

/// One mark as an SVG element.
fn svg_mark(m: &Mark) -> String {
    match m {
        Mark::Rect { xywh, fill, stroke } => {
            let [x, y, w, h] = xywh;
            let fill = fill.map_or("none".to_string(), Rgb::hex);
            let stroke = stroke.map_or(String::new(), |(c, sw)| {
                format!(" stroke=\"{}\" stroke-width=\"{sw}\"", c.hex())
            });
            format!(
                "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" \
                 fill=\"{fill}\"{stroke}/>"
            )
        }
        Mark::Line {
            points,
            color,
            width,
            dashed,
        } => {
            let dash = match dashed {
                true => format!(" stroke-dasharray=\"{} {}\"", DASH.0, DASH.1),
                false => String::new(),
            };
            format!(
                "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{width}\" \
                 stroke-linejoin=\"round\"{dash}/>",
                points_text(points),
                color.hex()
            )
        }
        Mark::Area {
            points,
            color,
            opacity,
        } => {
            format!(
                "<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"{opacity}\" stroke=\"none\"/>",
                points_text(points),
                color.hex()
            )
        }
        Mark::Dot { at, r, color } => format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{r}\" fill=\"{}\"/>",
            at.0,
            at.1,
            color.hex()
        ),
        Mark::Cross { at, r, color } => {
            let (x, y) = *at;
            format!(
                "<path d=\"M{:.1} {:.1}L{:.1} {:.1}M{:.1} {:.1}L{:.1} {:.1}\" stroke=\"{}\" \
                 stroke-width=\"{CROSS_STROKE}\"/>",
                x - r,
                y - r,
                x + r,
                y + r,
                x - r,
                y + r,
                x + r,
                y - r,
                color.hex()
            )
        }
        Mark::Text { .. } => svg_text(m),
    }
}

/// A text mark as an SVG `<text>`.
fn svg_text(m: &Mark) -> String {
    let Mark::Text {
        at,
        text,
        size,
        anchor,
        vertical,
    } = m
    else {
        return String::new();
    };
    let (x, y) = *at;
    let anchor = match anchor {
        Anchor::Start => "start",
        Anchor::Middle => "middle",
        Anchor::End => "end",
    };
    let turn = if *vertical {
        format!(" transform=\"rotate(-90 {x:.1} {y:.1})\"")
    } else {
        String::new()
    };
    format!(
        "<text x=\"{x:.1}\" y=\"{y:.1}\" font-size=\"{size}\" text-anchor=\"{anchor}\"{turn}>{}</text>",
        escape(text)
    )
}

/// `text` safe inside an XML element.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Width in pixels of `text` at `size` px in DejaVu Sans, from its advance widths (digits
/// 0.636 em, most lower-case letters 0.5–0.63 em), rounded up so that a layout built on it
/// never overlaps.
pub fn text_width(text: &str, size: f64) -> f64 {
    text.chars().map(advance).sum::<f64>() * size
}

/// Advance of one character in em, a little over DejaVu Sans's own.
fn advance(c: char) -> f64 {
    match c {
        ' ' | '.' | ',' | ':' | ';' | 'i' | 'j' | 'l' | '|' | '\'' => 0.34,
        '(' | ')' | '[' | ']' | 'f' | 't' | 'r' | '-' => 0.42,
        'm' | 'w' | 'M' | 'W' | '\u{2212}' | '×' => 0.9,
        c if c.is_uppercase() => 0.72,
        '\u{300}'..='\u{36f}' => 0.0,
        _ => 0.64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_sized() {
        let m = Mark::Text {
            at: (1.0, 2.0),
            text: "N_min <= 0 & more".into(),
            size: 14.0,
            anchor: Anchor::End,
            vertical: false,
        };
        assert_eq!(
            svg_mark(&m),
            "<text x=\"1.0\" y=\"2.0\" font-size=\"14\" text-anchor=\"end\">\
             N_min &lt;= 0 &amp; more</text>"
        );
    }

    #[test]
    fn digits_are_wider_than_dots() {
        assert!(text_width("0", 10.0) > 6.3 && text_width(".", 10.0) < text_width("0", 10.0));
    }
}
