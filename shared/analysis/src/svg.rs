//! A small SVG plotter for the two kinds of panel the paper shows: predicted-versus-true scatter
//! plots with the identity line, and histograms. Panels sit on a grid; text is DejaVu Sans, the
//! font [`crate::png`] embeds, so the SVG and the PNG look alike.

use std::fmt::Write;

pub const PANEL_WIDTH: f64 = 340.0;
pub const PANEL_HEIGHT: f64 = 310.0;
const MARGIN_LEFT: f64 = 58.0;
const MARGIN_RIGHT: f64 = 14.0;
const MARGIN_TOP: f64 = 30.0;
const MARGIN_BOTTOM: f64 = 48.0;
pub const FONT_FAMILY: &str = "DejaVu Sans";

/// What a panel draws.
#[derive(Clone, Debug, PartialEq)]
pub enum PanelContent {
    /// Points (x, y) and the line y = x.
    Scatter { x: Vec<f64>, y: Vec<f64> },
    /// A histogram of the values in `bins` equal bins.
    Histogram { values: Vec<f64>, bins: usize },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub content: PanelContent,
}

/// "Nice" tick positions (1, 2 or 5 × 10^k apart) covering [low, high], about `count` of them.
pub fn nice_ticks(low: f64, high: f64, count: usize) -> Vec<f64> {
    if !(low.is_finite() && high.is_finite()) || high <= low {
        return vec![low];
    }
    let raw = (high - low) / count.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * magnitude).find(|s| *s >= raw).unwrap_or(10.0 * magnitude);
    let first = (low / step).ceil() as i64;
    let last = (high / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn format_tick(value: f64, step: f64) -> String {
    let decimals = if step >= 1.0 { 0 } else { (-step.log10().floor()) as usize };
    format!("{value:.decimals$}")
}

/// The range of finite values, widened a little; (0, 1) if there are none.
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (low, high) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    if !low.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if high > low { 0.04 * (high - low) } else { 0.5 * low.abs().max(1.0) };
    (low - pad, high + pad)
}

struct Frame {
    left: f64,
    top: f64,
    width: f64,
    height: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        self.left + (x - self.x.0) / (self.x.1 - self.x.0) * self.width
    }
    fn py(&self, y: f64) -> f64 {
        self.top + self.height - (y - self.y.0) / (self.y.1 - self.y.0) * self.height
    }
}

fn draw_axes(out: &mut String, frame: &Frame, panel: &Panel, origin: (f64, f64)) {
    let (fx, fy, fw, fh) = (frame.left, frame.top, frame.width, frame.height);
    let _ = write!(
        out,
        r##"<rect x="{fx:.1}" y="{fy:.1}" width="{fw:.1}" height="{fh:.1}" fill="none" stroke="#333" stroke-width="1"/>"##
    );
    for (axis, (low, high)) in [(0, frame.x), (1, frame.y)] {
        let ticks = nice_ticks(low, high, 5);
        let step = if ticks.len() > 1 { ticks[1] - ticks[0] } else { 1.0 };
        for tick in ticks {
            let label = format_tick(tick, step);
            if axis == 0 {
                let x = frame.px(tick);
                let _ = write!(
                    out,
                    r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#333"/>"##,
                    fy + fh,
                    fy + fh + 4.0
                );
                let _ = write!(
                    out,
                    r#"<text x="{x:.1}" y="{:.1}" font-size="11" text-anchor="middle">{label}</text>"#,
                    fy + fh + 15.0
                );
            } else {
                let y = frame.py(tick);
                let _ =
                    write!(out, r##"<line x1="{:.1}" y1="{y:.1}" x2="{fx:.1}" y2="{y:.1}" stroke="#333"/>"##, fx - 4.0);
                let _ = write!(
                    out,
                    r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{label}</text>"#,
                    fx - 6.0,
                    y + 3.5
                );
            }
        }
    }
    let (ox, oy) = origin;
    let _ = write!(
        out,
        r#"<text x="{:.1}" y="{:.1}" font-size="13" text-anchor="middle" font-weight="bold">{}</text>"#,
        fx + fw / 2.0,
        oy + 18.0,
        escape(&panel.title)
    );
    let _ = write!(
        out,
        r#"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">{}</text>"#,
        fx + fw / 2.0,
        fy + fh + 32.0,
        escape(&panel.x_label)
    );
    let (lx, ly) = (ox + 13.0, fy + fh / 2.0);
    let _ = write!(
        out,
        r#"<text x="{lx:.1}" y="{ly:.1}" font-size="12" text-anchor="middle" transform="rotate(-90 {lx:.1} {ly:.1})">{}</text>"#,
        escape(&panel.y_label)
    );
}

fn draw_panel(out: &mut String, panel: &Panel, origin: (f64, f64)) {
    let (x_range, y_range, bars) = match &panel.content {
        PanelContent::Scatter { x, y } => {
            let range = padded_range(x.iter().chain(y.iter()).copied());
            (range, range, Vec::new())
        }
        PanelContent::Histogram { values, bins } => {
            let (low, high) = padded_range(values.iter().copied());
            let bins = (*bins).max(1);
            let width = (high - low) / bins as f64;
            let mut counts = vec![0usize; bins];
            for v in values.iter().filter(|v| v.is_finite()) {
                counts[(((v - low) / width) as usize).min(bins - 1)] += 1;
            }
            let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64 * 1.05;
            let bars: Vec<(f64, f64, usize)> = counts
                .iter()
                .enumerate()
                .map(|(i, &c)| (low + i as f64 * width, low + (i + 1) as f64 * width, c))
                .collect();
            ((low, high), (0.0, top), bars)
        }
    };
    let frame = Frame {
        left: origin.0 + MARGIN_LEFT,
        top: origin.1 + MARGIN_TOP,
        width: PANEL_WIDTH - MARGIN_LEFT - MARGIN_RIGHT,
        height: PANEL_HEIGHT - MARGIN_TOP - MARGIN_BOTTOM,
        x: x_range,
        y: y_range,
    };
    match &panel.content {
        PanelContent::Scatter { x, y } => {
            let mut path = String::new();
            for (&a, &b) in x.iter().zip(y).filter(|(a, b)| a.is_finite() && b.is_finite()) {
                let _ = write!(path, "M{:.1} {:.1}h0", frame.px(a), frame.py(b));
            }
            let _ = write!(
                out,
                r##"<path d="{path}" stroke="#174a85" stroke-opacity="0.6" stroke-width="5" stroke-linecap="round" fill="none"/>"##
            );
            let (l, h) = frame.x;
            let _ = write!(
                out,
                r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#c0392b" stroke-width="1.2"/>"##,
                frame.px(l),
                frame.py(l),
                frame.px(h),
                frame.py(h)
            );
        }
        PanelContent::Histogram { .. } => {
            for (low, high, count) in bars {
                let (x0, x1, y0) = (frame.px(low), frame.px(high), frame.py(count as f64));
                let _ = write!(
                    out,
                    r##"<rect x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}" fill="#1f5fa8" fill-opacity="0.7" stroke="#fff" stroke-width="0.5"/>"##,
                    (x1 - x0).max(0.0),
                    (frame.py(0.0) - y0).max(0.0)
                );
            }
        }
    }
    draw_axes(out, &frame, panel, origin);
}

/// A whole figure: panels left to right, `columns` per row, an optional caption line on top.
pub fn figure_svg(panels: &[Panel], columns: usize, heading: &str) -> String {
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let heading_height = if heading.is_empty() { 0.0 } else { 26.0 };
    let (width, height) = (columns as f64 * PANEL_WIDTH, rows as f64 * PANEL_HEIGHT + heading_height);
    let mut out = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="{FONT_FAMILY}, sans-serif">"#
    );
    out.push_str(r##"<rect width="100%" height="100%" fill="#fff"/>"##);
    if !heading.is_empty() {
        let _ = write!(
            out,
            r#"<text x="{:.1}" y="18" font-size="14" text-anchor="middle">{}</text>"#,
            width / 2.0,
            escape(heading)
        );
    }
    for (i, panel) in panels.iter().enumerate() {
        let origin = ((i % columns) as f64 * PANEL_WIDTH, heading_height + (i / columns) as f64 * PANEL_HEIGHT);
        draw_panel(&mut out, panel, origin);
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(nice_ticks(0.0, 10.0, 5), [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(nice_ticks(3.2, 9.9, 5), [4.0, 6.0, 8.0]);
        assert_eq!(nice_ticks(1.0, 1.0, 5), [1.0]);
    }
}
