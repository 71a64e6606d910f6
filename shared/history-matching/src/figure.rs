//! The implausibility maps of every pair of knobs as one SVG: below the diagonal the least
//! implausibility over the other knobs (green where ≤ 3, red where the region is ruled out),
//! above it the share of non-implausible points (the optical depth), the knobs on the diagonal.

use std::fmt::Write;

use crate::implausibility::NON_IMPLAUSIBLE;
use crate::region::PairMap;

const PANEL: f64 = 120.0;
const GAP: f64 = 6.0;
const MARGIN: f64 = 20.0;
const LEGEND: f64 = 70.0;
const FONT: &str = "DejaVu Sans";

/// A knob's label on the diagonal: its name and range.
#[derive(Clone, Debug, PartialEq)]
pub struct KnobLabel {
    pub name: String,
    pub low: String,
    pub high: String,
}

/// Implausibility 0 → green, 3 → yellow, 6 and above → red.
fn implausibility_colour(value: f64) -> String {
    let t = (value / (2.0 * NON_IMPLAUSIBLE)).clamp(0.0, 1.0);
    let (r, g) = if t < 0.5 { (2.0 * t, 0.75 + 0.25 * 2.0 * t) } else { (1.0, 1.0 - 1.6 * (t - 0.5)) };
    format!("rgb({:.0},{:.0},{:.0})", 255.0 * r, 255.0 * g.clamp(0.0, 1.0), 40.0)
}

/// Share 0 → white, 1 → dark blue.
fn share_colour(share: f64) -> String {
    let s = share.clamp(0.0, 1.0);
    format!("rgb({:.0},{:.0},{:.0})", 255.0 * (1.0 - 0.85 * s), 255.0 * (1.0 - 0.7 * s), 255.0 * (1.0 - 0.35 * s))
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn panel_origin(row: usize, column: usize) -> (f64, f64) {
    (MARGIN + column as f64 * (PANEL + GAP), MARGIN + 30.0 + row as f64 * (PANEL + GAP))
}

fn draw_cells(
    svg: &mut String,
    map: &PairMap,
    x0: f64,
    y0: f64,
    transpose: bool,
    colour: impl Fn(usize) -> Option<String>,
) {
    let cell = PANEL / map.grid as f64;
    for j in 0..map.grid {
        for i in 0..map.grid {
            let Some(fill) = colour(j * map.grid + i) else { continue };
            // x along the column's knob, y up along the row's knob.
            let (cx, cy) = if transpose { (j, i) } else { (i, j) };
            let x = x0 + cx as f64 * cell;
            let y = y0 + PANEL - (cy as f64 + 1.0) * cell;
            let _ = write!(
                svg,
                r#"<rect x="{x:.2}" y="{y:.2}" width="{:.2}" height="{:.2}" fill="{fill}"/>"#,
                cell + 0.05,
                cell + 0.05
            );
        }
    }
    let _ = write!(svg, r##"<rect x="{x0}" y="{y0}" width="{PANEL}" height="{PANEL}" fill="none" stroke="#444"/>"##);
}

/// The figure for `knobs.len()` knobs from their [`crate::pair_maps`].
pub fn implausibility_maps_svg(knobs: &[KnobLabel], maps: &[PairMap], heading: &str) -> String {
    let k = knobs.len();
    let width = 2.0 * MARGIN + k as f64 * (PANEL + GAP) + LEGEND;
    let height = 2.0 * MARGIN + 30.0 + k as f64 * (PANEL + GAP) + 30.0;
    let mut svg = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="{FONT}"><rect width="100%" height="100%" fill="white"/>"#
    );
    let _ = write!(svg, r#"<text x="{MARGIN}" y="{}" font-size="14">{}</text>"#, MARGIN + 10.0, escape(heading));
    for (i, knob) in knobs.iter().enumerate() {
        let (x, y) = panel_origin(i, i);
        let _ =
            write!(svg, r##"<rect x="{x}" y="{y}" width="{PANEL}" height="{PANEL}" fill="#f4f4f4" stroke="#444"/>"##);
        // Long names break at underscores onto up to four lines.
        let mut lines = vec![String::new()];
        for part in knob.name.split('_') {
            let count = lines.len();
            let line = lines.last_mut().expect("one line");
            if !line.is_empty() && line.len() + part.len() > 16 && count < 4 {
                lines.push(part.to_string());
            } else {
                if !line.is_empty() {
                    line.push('_');
                }
                line.push_str(part);
            }
        }
        for (n, line) in lines.iter().enumerate() {
            let _ = write!(
                svg,
                r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">{}</text>"#,
                x + PANEL / 2.0,
                y + 34.0 + 14.0 * n as f64,
                escape(line)
            );
        }
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" font-size="9">{}</text>"#,
            x + 3.0,
            y + PANEL - 4.0,
            escape(&knob.low)
        );
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" font-size="9" text-anchor="end">{}</text>"#,
            x + PANEL - 3.0,
            y + PANEL - 4.0,
            escape(&knob.high)
        );
    }
    for map in maps {
        // Below the diagonal: row = second knob (y), column = first knob (x).
        let (x, y) = panel_origin(map.second, map.first);
        draw_cells(&mut svg, map, x, y, false, |c| map.least[c].map(implausibility_colour));
        // Above it: row = first knob (y), column = second knob (x).
        let (x, y) = panel_origin(map.first, map.second);
        draw_cells(&mut svg, map, x, y, true, |c| map.non_implausible_share[c].map(share_colour));
    }
    // Legends.
    let lx = MARGIN + k as f64 * (PANEL + GAP) + 10.0;
    let top = MARGIN + 30.0;
    for step in 0..=12 {
        let value = step as f64 * 0.5;
        let y = top + 150.0 - step as f64 * 12.0;
        let _ =
            write!(svg, r#"<rect x="{lx}" y="{y}" width="16" height="12" fill="{}"/>"#, implausibility_colour(value));
        if step % 2 == 0 {
            let _ = write!(svg, r#"<text x="{}" y="{}" font-size="9">{value:.0}</text>"#, lx + 20.0, y + 9.0);
        }
    }
    let _ = write!(svg, r#"<text x="{lx}" y="{}" font-size="9">least I</text>"#, top - 6.0);
    let top = top + 200.0;
    for step in 0..=10 {
        let share = step as f64 / 10.0;
        let y = top + 120.0 - step as f64 * 12.0;
        let _ = write!(svg, r#"<rect x="{lx}" y="{y}" width="16" height="12" fill="{}"/>"#, share_colour(share));
        if step % 5 == 0 {
            let _ = write!(svg, r#"<text x="{}" y="{}" font-size="9">{share:.1}</text>"#, lx + 20.0, y + 9.0);
        }
    }
    let _ = write!(svg, r#"<text x="{lx}" y="{}" font-size="9">share I ≤ 3</text>"#, top - 6.0);
    let _ = write!(
        svg,
        r#"<text x="{MARGIN}" y="{:.0}" font-size="10">Below the diagonal: the least largest implausibility over the other knobs (x: the column's knob, y: the row's). Above: the share of points with largest implausibility ≤ 3.</text>"#,
        height - MARGIN + 4.0
    );
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{pair_maps, sample_cube};

    #[test]
    fn the_figure_has_a_panel_per_pair_and_a_label_per_knob() {
        let points = sample_cube(500, 3, 1);
        let largest: Vec<f64> = points.iter().map(|p| 6.0 * p[0]).collect();
        let maps = pair_maps(&points, &largest, 8);
        let knobs: Vec<KnobLabel> = ["lv_max_elastance_mmhg_per_ml", "k_s", "radius"]
            .iter()
            .map(|n| KnobLabel { name: n.to_string(), low: "0".into(), high: "1".into() })
            .collect();
        let svg = implausibility_maps_svg(&knobs, &maps, "wave 1 & <test>");
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert!(svg.contains("wave 1 &amp; &lt;test&gt;"));
        assert!(svg.contains(">lv_max_elastance<") && svg.contains(">mmhg_per_ml<"), "{svg}");
        // 3 pairs × 2 panels × 64 cells, the diagonal's 3 boxes and 6 frames, the legends' 24 swatches.
        assert_eq!(svg.matches("<rect").count(), 1 + 3 + 6 * 64 + 6 + 13 + 11);
        assert_eq!(implausibility_colour(0.0), "rgb(0,191,40)");
        assert_eq!(implausibility_colour(9.0), implausibility_colour(6.0));
    }
}
