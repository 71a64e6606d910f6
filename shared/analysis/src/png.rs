//! SVG → PNG with resvg (pure Rust) and the embedded DejaVu Sans (`fonts/`, Bitstream Vera
//! licence), so the figures render the same everywhere and no system font is read.

use resvg::{tiny_skia, usvg};
use std::fmt;

/// DejaVu Sans 2.37 (Debian `fonts-dejavu-core`); see `fonts/README.md`.
const DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Pixels per SVG unit: figures are rendered at twice their nominal size for print.
pub const PNG_SCALE: f32 = 2.0;

#[derive(Clone, Debug, PartialEq)]
pub enum PngError {
    /// The SVG does not parse.
    Svg(String),
    /// The image would be empty or too large to allocate.
    Size {
        width: f32,
        height: f32,
    },
    Encode(String),
}

impl fmt::Display for PngError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PngError::Svg(message) => write!(f, "figure SVG does not parse: {message}"),
            PngError::Size { width, height } => write!(f, "figure of {width} × {height} cannot be rendered"),
            PngError::Encode(message) => write!(f, "PNG encoding failed: {message}"),
        }
    }
}

impl std::error::Error for PngError {}

/// The SVG rendered at [`PNG_SCALE`], as PNG bytes.
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, PngError> {
    let mut options = usvg::Options { font_family: crate::svg::FONT_FAMILY.to_string(), ..usvg::Options::default() };
    options.fontdb_mut().load_font_data(DEJAVU_SANS.to_vec());
    let tree = usvg::Tree::from_str(svg, &options).map_err(|e| PngError::Svg(e.to_string()))?;
    let size = tree.size();
    let (width, height) = (size.width() * PNG_SCALE, size.height() * PNG_SCALE);
    let mut pixmap =
        tiny_skia::Pixmap::new(width.ceil() as u32, height.ceil() as u32).ok_or(PngError::Size { width, height })?;
    resvg::render(&tree, tiny_skia::Transform::from_scale(PNG_SCALE, PNG_SCALE), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| PngError::Encode(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::svg::{figure_svg, Panel, PanelContent, PANEL_HEIGHT, PANEL_WIDTH};

    #[test]
    fn a_figure_is_well_formed_svg_and_decodes_as_png_of_the_right_size() {
        let panels = vec![
            Panel {
                title: "ff: r = 0.91".into(),
                x_label: "true aPWV (m/s)".into(),
                y_label: "predicted (m/s)".into(),
                content: PanelContent::Scatter { x: vec![5.0, 6.0, 7.5, 9.0], y: vec![5.2, 6.1, 7.0, 9.4] },
            },
            Panel {
                title: "HR (bpm) <mean 74>".into(),
                x_label: "HR".into(),
                y_label: "count".into(),
                content: PanelContent::Histogram { values: vec![60.0, 70.0, 71.0, 90.0, 100.0], bins: 4 },
            },
        ];
        let svg = figure_svg(&panels, 2, "A & B");
        let tree = usvg::Tree::from_str(&svg, &usvg::Options::default()).expect("well-formed SVG");
        assert_eq!(tree.size().width(), 2.0 * PANEL_WIDTH as f32);
        assert!(svg.contains("&lt;mean 74&gt;") && svg.contains("A &amp; B"));
        let png = svg_to_png(&svg).unwrap();
        let decoded = tiny_skia::Pixmap::decode_png(&png).expect("PNG decodes");
        assert_eq!(decoded.width(), (2.0 * PANEL_WIDTH as f32 * PNG_SCALE) as u32);
        assert_eq!(decoded.height(), ((PANEL_HEIGHT as f32 + 26.0) * PNG_SCALE) as u32);
        let dark = decoded.pixels().iter().filter(|p| p.red() < 100 && p.green() < 100 && p.blue() < 100).count();
        assert!(dark > 500, "text and axes were drawn ({dark} dark pixels)");
    }
}
