//! Charts as SVG strings (plotters' SVG backend, no system fonts). Every chart has a title,
//! axis labels with units, a legend and a caption. Series take the Okabe–Ito colours (safe for
//! the common colour-vision deficiencies) and, in addition, distinct dash patterns and markers,
//! so they read in greyscale print too. The legend sits in its own column right of the plot
//! and shows each series with its own colour and dash pattern: it never covers data.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::model::TrackLayout;

/// Chart size (SVG user units ≈ px).
pub const W: u32 = 1000;
/// Chart height.
pub const H: u32 = 560;

type Res<T> = Result<T, String>;

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("chart drawing failed: {e:?}")
}

/// Okabe–Ito colours (Okabe & Ito, *Color Universal Design*, 2008) without the yellow, too
/// faint on white: black, orange, sky blue, bluish green, blue, vermilion, reddish purple.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 0, 0),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 158, 115),
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(204, 121, 167),
];

/// Dash patterns (dash, gap) in px; (0, 0) is a solid line. Series i takes pattern i mod 4.
pub const DASHES: [(u32, u32); 4] = [(0, 0), (12, 6), (3, 4), (20, 5)];

/// Width of the legend column at the right of a chart (px).
const LEGEND_W: u32 = 240;

/// Colour and dash pattern of series i.
pub fn series_style(i: usize) -> (RGBColor, (u32, u32)) {
    (PALETTE[i % PALETTE.len()], DASHES[i % DASHES.len()])
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
enum Mark {
    /// A line sample with the series' colour, dash pattern and width.
    Line(RGBColor, (u32, u32), u32),
    /// A marker: 0 filled circle, 1 filled triangle, 2 cross, 3 open circle with an up arrow.
    Marker(u8, RGBColor),
    /// A shaded box in the colour (a zone).
    Fill(RGBColor),
}

/// Draw a line series (no legend entry: see [`draw_legend`]).
fn draw_line<'a, 'b>(
    ch: &mut ChartContext<
        'a,
        SVGBackend<'b>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    pts: Vec<(f64, f64)>,
    (colour, dash, width): (RGBColor, (u32, u32), u32),
) -> Res<()> {
    let style = ShapeStyle::from(&colour).stroke_width(width);
    if dash.0 == 0 {
        ch.draw_series(LineSeries::new(pts, style)).map_err(err)?;
    } else {
        ch.draw_series(DashedLineSeries::new(pts, dash.0, dash.1, style)).map_err(err)?;
    }
    Ok(())
}

/// A marker of `shape` at a backend point.
fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    shape: u8,
    colour: RGBColor,
    (x, y): (i32, i32),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match shape {
        0 => area.draw(&Circle::new((x, y), 5, colour.filled())),
        1 => area.draw(&TriangleMarker::new((x, y), 7, colour.filled())),
        2 => area.draw(&Cross::new((x, y), 6, colour.stroke_width(2))),
        _ => {
            area.draw(&Circle::new((x, y), 6, colour.stroke_width(2)))?;
            area.draw(&PathElement::new(vec![(x, y - 8), (x, y - 24)], colour.stroke_width(2)))?;
            area.draw(&PathElement::new(vec![(x - 5, y - 18), (x, y - 25), (x + 5, y - 18)], colour.stroke_width(2)))
        }
    }
}

/// The legend column: one entry per line, long labels wrapped.
fn draw_legend(area: &DrawingArea<SVGBackend, Shift>, entries: &[(String, Mark)]) -> Res<()> {
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    let mut y = 50;
    for (label, mark) in entries {
        match *mark {
            Mark::Line(c, dash, w) => {
                let style = ShapeStyle::from(&c).stroke_width(w);
                if dash.0 == 0 {
                    area.draw(&PathElement::new(vec![(6, y), (40, y)], style)).map_err(err)?;
                } else {
                    let mut x = 6;
                    while x < 40 {
                        area.draw(&PathElement::new(vec![(x, y), ((x + dash.0 as i32).min(40), y)], style))
                            .map_err(err)?;
                        x += (dash.0 + dash.1) as i32;
                    }
                }
            }
            Mark::Marker(shape, c) => marker(area, shape, c, (23, y + if shape == 3 { 6 } else { 0 })).map_err(err)?,
            Mark::Fill(c) => {
                area.draw(&Rectangle::new([(6, y - 6), (40, y + 6)], c.mix(ZONE_ALPHA).filled())).map_err(err)?
            }
        }
        let mut line = String::new();
        let mut lines = Vec::new();
        for word in label.split(' ') {
            if !line.is_empty() && line.chars().count() + word.chars().count() > 27 {
                lines.push(std::mem::take(&mut line));
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
        lines.push(line);
        for (k, l) in lines.iter().enumerate() {
            area.draw(&Text::new(l.clone(), (48, y - 7 + 15 * k as i32), font.clone())).map_err(err)?;
        }
        y += 15 * lines.len() as i32 + 12 + if matches!(mark, Mark::Marker(3, _)) { 10 } else { 0 };
    }
    Ok(())
}

/// A line series.
pub struct Series<'a> {
    /// Legend label.
    pub label: String,
    /// Points (x, y).
    pub points: &'a [(f64, f64)],
}

/// Positions of the slab joints (thin) and base joints (thick) within [x0, x1] (m): the
/// middle of each gap.
fn joints(layout: &TrackLayout, x0: f64, x1: f64) -> (Vec<f64>, Vec<f64>) {
    let st = &layout.slab_start_m;
    let gap = if st.len() > 1 { st[1] - st[0] - layout.slab_length_m } else { 0.0 };
    let (mut slab, mut base) = (Vec::new(), Vec::new());
    for (i, &s) in st.iter().enumerate().skip(1) {
        let x = s - 0.5 * gap;
        if x >= x0 && x <= x1 {
            if i % layout.slabs_per_base == 0 {
                base.push(x);
            } else {
                slab.push(x);
            }
        }
    }
    (slab, base)
}

fn caption(area: &DrawingArea<SVGBackend, Shift>, text: &str) -> Res<()> {
    area.draw(&Text::new(text.to_string(), (20, 14), ("sans-serif", 15).into_font().color(&BLACK))).map_err(err)
}

fn range(points: &[&[(f64, f64)]], pad: f64) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in points {
        for &(x, y) in *s {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if x0 > x1 {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let dy = (y1 - y0).max(1e-9) * pad;
    (x0, x1, y0 - dy, y1 + dy)
}

/// A line chart over the track with horizontal limit lines and, below it, a strip with the
/// settlement and the slab (thin) and base (thick) joints on the same distance axis.
#[allow(clippy::too_many_arguments)]
pub fn track_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    limits: &[(String, f64)],
    layout: &TrackLayout,
    settlement_mm: &[(f64, f64)],
    caption_text: &str,
) -> Res<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, bottom) = root.split_vertically(H - 170);
        let (track_area, cap) = bottom.split_vertically(120);
        let (top, legend_area) = top.split_horizontally(W - LEGEND_W);
        let (track_area, _) = track_area.split_horizontally(W - LEGEND_W);
        let pts: Vec<&[(f64, f64)]> = series.iter().map(|s| s.points).collect();
        let (x0, x1, mut y0, mut y1) = range(&pts, 0.08);
        for (_, l) in limits {
            y0 = y0.min(*l - 0.05 * (y1 - y0).abs());
            y1 = y1.max(*l + 0.05 * (y1 - y0).abs());
        }
        let mut ch = ChartBuilder::on(&top)
            .caption(title, ("sans-serif", 24))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        ch.configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 15))
            .light_line_style(WHITE)
            .draw()
            .map_err(err)?;
        let mut entries = Vec::new();
        for (i, sr) in series.iter().enumerate() {
            let (c, dash) = series_style(i);
            draw_line(&mut ch, sr.points.to_vec(), (c, dash, 2))?;
            entries.push((sr.label.clone(), Mark::Line(c, dash, 2)));
        }
        for (name, l) in limits {
            draw_line(&mut ch, vec![(x0, *l), (x1, *l)], (BLACK, LIMIT_DASH, 1))?;
            entries.push((name.clone(), Mark::Line(BLACK, LIMIT_DASH, 1)));
        }
        draw_legend(&legend_area, &entries)?;
        // Track strip.
        let zmax = settlement_mm.iter().map(|p| p.1).fold(0.0f64, f64::max).max(1.0);
        let mut tc = ChartBuilder::on(&track_area)
            .margin_left(10)
            .margin_right(10)
            .x_label_area_size(28)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, (zmax * 1.1)..(-0.1 * zmax))
            .map_err(err)?;
        tc.configure_mesh()
            .x_desc("position along the track (m)")
            .y_desc("settlement (mm)")
            .y_labels(3)
            .label_style(("sans-serif", 13))
            .light_line_style(WHITE)
            .draw()
            .map_err(err)?;
        let (sj, bj) = joints(layout, x0, x1);
        for x in sj {
            tc.draw_series(LineSeries::new(
                vec![(x, zmax * 1.1), (x, -0.1 * zmax)],
                ShapeStyle::from(&RGBColor(150, 150, 150)).stroke_width(1),
            ))
            .map_err(err)?;
        }
        for x in bj {
            tc.draw_series(LineSeries::new(
                vec![(x, zmax * 1.1), (x, -0.1 * zmax)],
                ShapeStyle::from(&BLACK).stroke_width(3),
            ))
            .map_err(err)?;
        }
        let sett: Vec<(f64, f64)> = settlement_mm.iter().cloned().filter(|p| p.0 >= x0 && p.0 <= x1).collect();
        tc.draw_series(LineSeries::new(sett, ShapeStyle::from(&BLACK).stroke_width(2))).map_err(err)?;
        caption(
            &cap,
            &format!("{caption_text} — lower strip: subgrade settlement, slab joints (thin) and base joints (thick)"),
        )?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

/// A plain line chart (static profiles), y axis optionally reversed (displacement positive
/// downward drawn downward).
#[allow(clippy::too_many_arguments)]
pub fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    y_down: bool,
    stems: bool,
    caption_text: &str,
    x_range: Option<(f64, f64)>,
) -> Res<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, cap) = root.split_vertically(H - 50);
        let (top, legend_area) = top.split_horizontally(W - LEGEND_W);
        let pts: Vec<&[(f64, f64)]> = series.iter().map(|s| s.points).collect();
        let (mut x0, mut x1, mut y0, mut y1) = range(&pts, 0.08);
        if let Some((a, b)) = x_range {
            x0 = a;
            x1 = b;
        }
        if stems {
            y0 = y0.min(0.0);
            y1 = y1.max(0.0);
        }
        let yr = if y_down { y1..y0 } else { y0..y1 };
        let mut ch = ChartBuilder::on(&top)
            .caption(title, ("sans-serif", 24))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, yr)
            .map_err(err)?;
        ch.configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 15))
            .light_line_style(WHITE)
            .draw()
            .map_err(err)?;
        let mut entries = Vec::new();
        for (i, sr) in series.iter().enumerate() {
            let (c, dash) = series_style(i);
            let pts: Vec<(f64, f64)> = sr.points.iter().cloned().filter(|p| p.0 >= x0 && p.0 <= x1).collect();
            if stems {
                let style = ShapeStyle::from(&c).stroke_width(1);
                for &(x, y) in &pts {
                    ch.draw_series(LineSeries::new(vec![(x, 0.0), (x, y)], style)).map_err(err)?;
                }
                ch.draw_series(pts.iter().map(|&(x, y)| Circle::new((x, y), 2, style.filled()))).map_err(err)?;
                entries.push((sr.label.clone(), Mark::Marker(0, c)));
            } else {
                draw_line(&mut ch, pts, (c, dash, 2))?;
                entries.push((sr.label.clone(), Mark::Line(c, dash, 2)));
            }
        }
        draw_legend(&legend_area, &entries)?;
        caption(&cap, caption_text)?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

/// Opacity of a shaded zone.
const ZONE_ALPHA: f64 = 0.3;

/// The measured profile (chainage m, settlement mm) with the zones of the line that fail
/// shaded, one colour per speed (`zones`: speed label, (from, to) chainage m). A zone is drawn
/// at least 0.4 % of the axis wide, so that a short one stays visible on a long line.
pub fn profile_chart(pts: &[(f64, f64)], zones: &[(String, Vec<(f64, f64)>)], caption_text: &str) -> Res<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, cap) = root.split_vertically(H - 50);
        let (top, legend_area) = top.split_horizontally(W - LEGEND_W);
        let (x0, x1, y0, y1) = range(&[pts], 0.08);
        let mut ch = ChartBuilder::on(&top)
            .caption("Measured settlement profile and the zones that fail", ("sans-serif", 24))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y1..y0)
            .map_err(err)?;
        ch.configure_mesh()
            .x_desc("chainage (m)")
            .y_desc("settlement (mm, positive downward, drawn down)")
            .label_style(("sans-serif", 15))
            .light_line_style(WHITE)
            .draw()
            .map_err(err)?;
        let mut entries = Vec::new();
        let min_w = 0.004 * (x1 - x0);
        for (i, (label, z)) in zones.iter().enumerate() {
            let (c, _) = series_style(i + 1);
            for &(a, b) in z {
                let m = 0.5 * (a + b);
                let h = 0.5 * (b - a).max(min_w);
                ch.draw_series(std::iter::once(Rectangle::new([(m - h, y1), (m + h, y0)], c.mix(ZONE_ALPHA).filled())))
                    .map_err(err)?;
            }
            entries.push((format!("fails at {label}"), Mark::Fill(c)));
        }
        let (c, dash) = series_style(0);
        draw_line(&mut ch, pts.to_vec(), (c, dash, 2))?;
        entries.insert(0, ("settlement".to_string(), Mark::Line(c, dash, 2)));
        draw_legend(&legend_area, &entries)?;
        caption(&cap, caption_text)?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

/// The governing index of a point that passes up to the bracket maximum (A* ≥ it): drawn as
/// an open marker with an up arrow, not as a result.
pub const CUT_OFF: usize = usize::MAX;

/// Line style of the limits drawn across a chart.
const LIMIT_DASH: (u32, u32) = (2, 6);

/// The axes of an A*(λ) chart on `area`: λ (m) across, with half a metre either side of the
/// points' range, and A* (mm) up from 0.
fn amplitude_axes<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    title: &str,
    all: &[(f64, f64)],
) -> Res<
    ChartContext<
        'a,
        SVGBackend<'b>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
> {
    let (x0, x1, _, y1) = range(&[all], 0.1);
    let mut ch = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 24))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d((x0 - 0.5)..(x1 + 0.5), 0.0..y1)
        .map_err(err)?;
    ch.configure_mesh()
        .x_desc("settlement wavelength λ (m)")
        .y_desc("allowable amplitude A* (mm)")
        .label_style(("sans-serif", 15))
        .light_line_style(WHITE)
        .draw()
        .map_err(err)?;
    Ok(ch)
}

/// Allowable amplitude against wavelength, one line per speed, marker by governing criterion.
/// `curves`: (speed label, points (λ, A*, governing index or [`CUT_OFF`])).
pub fn envelope_chart(
    title: &str,
    curves: &[(String, Vec<(f64, f64, usize)>)],
    criteria: &[String],
    caption_text: &str,
) -> Res<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, cap) = root.split_vertically(H - 50);
        let (top, legend_area) = top.split_horizontally(W - LEGEND_W);
        let all: Vec<(f64, f64)> = curves.iter().flat_map(|c| c.1.iter().map(|p| (p.0, p.1))).collect();
        let mut ch = amplitude_axes(&top, title, &all)?;
        let mut entries = Vec::new();
        for (i, (label, pts)) in curves.iter().enumerate() {
            let (c, dash) = series_style(i);
            draw_line(&mut ch, pts.iter().map(|p| (p.0, p.1)).collect(), (c, dash, 2))?;
            entries.push((label.clone(), Mark::Line(c, dash, 2)));
            let plot = ch.plotting_area().strip_coord_spec();
            for &(x, y, g) in pts {
                let at = ch.backend_coord(&(x, y));
                let (x0p, y0p) = plot.get_base_pixel();
                let shape = if g == CUT_OFF { 3 } else { (g % 3) as u8 };
                marker(&plot, shape, c, (at.0 - x0p, at.1 - y0p)).map_err(err)?;
            }
        }
        for (g, name) in criteria.iter().enumerate() {
            entries.push((format!("marker: governed by {name}"), Mark::Marker((g % 3) as u8, BLACK)));
        }
        if curves.iter().any(|c| c.1.iter().any(|p| p.2 == CUT_OFF)) {
            entries.push((
                "open marker with arrow: every amplitude up to the bracket maximum passes (A* ≥ it)".into(),
                Mark::Marker(3, BLACK),
            ));
        }
        draw_legend(&legend_area, &entries)?;
        caption(&cap, caption_text)?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

/// One speed of a [`band_chart`]: its label and, per wavelength, (λ, worst A*, quantile A*,
/// median A*) in mm.
pub type Band = (String, Vec<(f64, f64, f64, f64)>);

/// The design value A*(λ) over rail irregularity samples: per speed, the band between the
/// worst sample (solid line) and the median (dashed) shaded, the quantile dotted inside it.
pub fn band_chart(title: &str, bands: &[Band], quantile: f64, caption_text: &str) -> Res<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, cap) = root.split_vertically(H - 50);
        let (top, legend_area) = top.split_horizontally(W - LEGEND_W);
        let all: Vec<(f64, f64)> =
            bands.iter().flat_map(|b| b.1.iter().flat_map(|p| [(p.0, p.1), (p.0, p.2), (p.0, p.3)])).collect();
        let mut ch = amplitude_axes(&top, title, &all)?;
        let mut entries = Vec::new();
        for (i, (label, pts)) in bands.iter().enumerate() {
            let (c, _) = series_style(i);
            let mut poly: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
            poly.extend(pts.iter().rev().map(|p| (p.0, p.3)));
            ch.draw_series(std::iter::once(Polygon::new(poly, c.mix(ZONE_ALPHA).filled()))).map_err(err)?;
            draw_line(&mut ch, pts.iter().map(|p| (p.0, p.1)).collect(), (c, DASHES[0], 2))?;
            draw_line(&mut ch, pts.iter().map(|p| (p.0, p.2)).collect(), (c, DASHES[2], 1))?;
            draw_line(&mut ch, pts.iter().map(|p| (p.0, p.3)).collect(), (c, DASHES[1], 2))?;
            entries.push((format!("{label}: worst to median"), Mark::Fill(c)));
        }
        entries.push(("solid: worst sample".into(), Mark::Line(BLACK, DASHES[0], 2)));
        entries.push((format!("dotted: {quantile}-quantile"), Mark::Line(BLACK, DASHES[2], 1)));
        entries.push(("dashed: median".into(), Mark::Line(BLACK, DASHES[1], 2)));
        draw_legend(&legend_area, &entries)?;
        caption(&cap, caption_text)?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

/// Heat map λ × position of A* with the values printed in the cells (darker = smaller A*).
pub fn heat_map(
    title: &str,
    wavelengths: &[f64],
    positions: &[u32],
    cell: &dyn Fn(f64, u32) -> Option<(f64, String)>,
    amp_max: f64,
    caption_text: &str,
) -> Res<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, cap) = root.split_vertically(H - 50);
        let (nx, ny) = (positions.len(), wavelengths.len());
        let mut ch = ChartBuilder::on(&top)
            .caption(title, ("sans-serif", 24))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
            .map_err(err)?;
        ch.configure_mesh()
            .disable_mesh()
            .x_desc("trough position across the base section (1 = section start, 8 = its end)")
            .y_desc("wavelength λ (m)")
            .x_labels(0)
            .y_labels(0)
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        // Tick labels at the cell centres (drawn in pixel coordinates, outside the plot area).
        let font = ("sans-serif", 15).into_font().color(&BLACK);
        for (ix, p) in positions.iter().enumerate() {
            let (px, py) = ch.backend_coord(&(ix as f64 + 0.5, 0.0));
            root.draw(&Text::new(p.to_string(), (px - 4, py + 6), font.clone())).map_err(err)?;
        }
        for (iy, w) in wavelengths.iter().enumerate() {
            let (px, py) = ch.backend_coord(&(0.0, iy as f64 + 0.5));
            root.draw(&Text::new(format!("{w}"), (px - 34, py - 8), font.clone())).map_err(err)?;
        }
        // Legend: the shade scale.
        for (k, (label, t)) in [
            ("A* = 0", 0.0),
            (&*format!("A* = {:.0} mm", amp_max / 2.0), 0.5),
            (&*format!("A* ≥ {amp_max:.0} mm"), 1.0),
        ]
        .iter()
        .enumerate()
        {
            let g = (70.0 + 180.0 * t) as u8;
            let x = W as i32 - 420 + 140 * k as i32;
            root.draw(&Rectangle::new([(x, 42), (x + 22, 58)], RGBColor(g, g, g).filled())).map_err(err)?;
            root.draw(&Rectangle::new([(x, 42), (x + 22, 58)], BLACK.stroke_width(1))).map_err(err)?;
            root.draw(&Text::new(label.to_string(), (x + 28, 44), ("sans-serif", 14).into_font().color(&BLACK)))
                .map_err(err)?;
        }
        for (iy, &w) in wavelengths.iter().enumerate() {
            for (ix, &p) in positions.iter().enumerate() {
                if let Some((a, text)) = cell(w, p) {
                    let t = (a / amp_max).clamp(0.0, 1.0);
                    let g = (70.0 + 180.0 * t) as u8;
                    let fill = RGBColor(g, g, g);
                    ch.draw_series(std::iter::once(Rectangle::new(
                        [(ix as f64, iy as f64), (ix as f64 + 1.0, iy as f64 + 1.0)],
                        fill.filled(),
                    )))
                    .map_err(err)?;
                    let ink = if g < 150 { WHITE } else { BLACK };
                    ch.draw_series(std::iter::once(Text::new(
                        text,
                        (ix as f64 + 0.12, iy as f64 + 0.62),
                        ("sans-serif", 14).into_font().color(&ink),
                    )))
                    .map_err(err)?;
                }
            }
        }
        caption(&cap, caption_text)?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The envelope chart uses the Okabe–Ito colours, draws its legend in the column right of
    /// the plot (x beyond the plot's width), and marks a cut-off design value with the open
    /// marker and arrow, explained in the legend.
    #[test]
    fn envelope_chart_colours_legend_and_cut_off() {
        let curves = vec![
            ("200 km/h".to_string(), vec![(5.0, 60.0, CUT_OFF), (8.0, 18.0, 0)]),
            ("350 km/h".to_string(), vec![(5.0, 2.5, 1), (8.0, 5.4, 1)]),
        ];
        let svg = envelope_chart("t", &curves, &["a".into(), "b".into()], "c").unwrap();
        assert!(svg.contains("#E69F00"), "the second series is Okabe–Ito orange");
        assert!(svg.contains("open marker with arrow"), "the cut-off is explained in the legend");
        // Legend text sits right of the plot area.
        let legend_x: Vec<f64> = svg
            .match_indices(">200 km/h<")
            .map(|(i, _)| {
                let tag = &svg[svg[..i].rfind("<text").unwrap()..i];
                let x = tag.split("x=\"").nth(1).unwrap();
                x[..x.find('"').unwrap()].parse().unwrap()
            })
            .collect();
        assert!(legend_x.iter().all(|&x| x > f64::from(W - LEGEND_W)), "{legend_x:?}");
        // Without a cut-off point the legend has no such entry.
        let svg = envelope_chart("t", &curves[1..], &["a".into(), "b".into()], "c").unwrap();
        assert!(!svg.contains("open marker with arrow"));
    }
}
