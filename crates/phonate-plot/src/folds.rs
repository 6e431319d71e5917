//! Animation of the vocal folds (Childers A10.8: "the animation of vocal fold
//! vibration"): both folds' medial surfaces ξ(y, z) drawn as a projected 3-D
//! wireframe, a superior view of the glottis, and the glottographic traces with
//! a cursor at the frame's time.
//!
//! The module takes plain arrays (no kinematics), so any model that can give
//! ξ on a grid (ribbon, two-mass panels) can be animated. Output is
//! deterministic: fixed axes over all frames, no clocks, no randomness.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::{ensure_font, legend_strip, render, strip_px, tick_label, tick_step, tick_step_n, Canvas, PlotError, CAPTION_PX, LABEL_PX, TITLE_PX};

/// One trace under the fold views; all traces of a panel share its y axis.
pub struct Trace<'a> {
    pub label: &'a str,
    pub values: &'a [f64],
}

/// A panel of traces against the common time axis.
pub struct TracePanel<'a> {
    pub y_label: &'a str,
    pub traces: Vec<Trace<'a>>,
}

/// Everything an animation shows.
pub struct FoldAnimation<'a> {
    pub title: &'a str,
    /// Duct centres along the length, posterior (0) to anterior (L), cm (M values).
    pub y_cm: &'a [f64],
    /// Depth levels, inferior (0) to superior (T), cm (N values).
    pub z_cm: &'a [f64],
    pub length_cm: f64,
    pub thickness_cm: f64,
    /// ξ of one fold for each frame, row-major `[j * N + k]`, cm.
    pub frames_xi_cm: &'a [Vec<f64>],
    /// Time of each frame, s (the cursor).
    pub frame_t_s: &'a [f64],
    /// Time axis of the traces, s.
    pub t_s: &'a [f64],
    pub panels: Vec<TracePanel<'a>>,
    /// Lateral exaggeration of the drawings (ξ is ~10× smaller than L).
    pub lateral_scale: f64,
}

const AZIMUTH_RAD: f64 = 0.6;
const ELEVATION_RAD: f64 = 0.45;
const FOLD_COLORS: [RGBColor; 2] = [RGBColor(200, 40, 40), RGBColor(40, 70, 200)];
const TRACE_COLORS: [RGBColor; 4] = [BLUE, RED, RGBColor(0, 140, 0), MAGENTA];

/// Orthographic view of a point (lateral X, length Y, vertical Z), cm → screen.
fn project(x: f64, y: f64, z: f64) -> (f64, f64) {
    let (sa, ca) = AZIMUTH_RAD.sin_cos();
    let (se, ce) = ELEVATION_RAD.sin_cos();
    let x1 = x * ca - y * sa;
    let y1 = x * sa + y * ca;
    (x1, z * ce + y1 * se)
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    crate::lines::padded_range(v, 0.06)
}

impl FoldAnimation<'_> {
    fn n(&self) -> (usize, usize) {
        (self.y_cm.len(), self.z_cm.len())
    }
    fn check(&self) -> Result<(), PlotError> {
        let (m, n) = self.n();
        if m == 0 || n < 2 || self.frames_xi_cm.is_empty() || self.frames_xi_cm.len() != self.frame_t_s.len() {
            return Err(PlotError("fold animation: need M >= 1, N >= 2 and one time per frame".into()));
        }
        if self.frames_xi_cm.iter().any(|f| f.len() != m * n) {
            return Err(PlotError(format!("fold animation: every frame needs M x N = {} values", m * n)));
        }
        if self.panels.iter().flat_map(|p| &p.traces).any(|t| t.values.len() != self.t_s.len()) {
            return Err(PlotError("fold animation: every trace needs one value per time".into()));
        }
        Ok(())
    }
    /// Drawn (clipped, exaggerated) lateral position of one fold's surface.
    fn lateral(&self, xi: f64) -> f64 {
        self.lateral_scale * xi.max(0.0)
    }
    fn draw_frame<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, c: &Canvas, idx: usize) -> Result<(), PlotError> {
        let e = PlotError::from_any;
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(&format!("{}   t = {:.2} ms", self.title, 1e3 * self.frame_t_s[idx]), ("sans-serif", c.font(CAPTION_PX))).map_err(e)?;
        let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 * 11 / 20);
        let (left, right) = top.split_horizontally(top.dim_in_pixel().0 * 3 / 5);
        self.draw_3d(&left, c, idx)?;
        self.draw_superior(&right, c, idx)?;
        self.draw_traces(&bottom, c, idx)
    }
    fn draw_3d<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, c: &Canvas, idx: usize) -> Result<(), PlotError> {
        let e = PlotError::from_any;
        let (m, n) = self.n();
        // Fixed axes: the box spanned by the largest drawn excursion of any frame.
        let xmax = self.frames_xi_cm.iter().flatten().map(|&v| self.lateral(v)).fold(0.0, f64::max).max(1e-3);
        let corners = [-xmax, xmax].into_iter().flat_map(|x| [0.0, self.length_cm].into_iter().flat_map(move |y| [0.0, self.thickness_cm].into_iter().map(move |z| project(x, y, z))));
        let pts: Vec<(f64, f64)> = corners.collect();
        let (u0, u1) = range(pts.iter().map(|p| p.0));
        let (v0, v1) = range(pts.iter().map(|p| p.1));
        let mut chart = ChartBuilder::on(area)
            .margin(c.px(6))
            .caption(format!("both folds, medial surfaces (lateral ×{})", self.lateral_scale), ("sans-serif", c.font(TITLE_PX)))
            .build_cartesian_2d(u0..u1, v0..v1)
            .map_err(e)?;
        let xi = &self.frames_xi_cm[idx];
        // Thin out dense grids to at most ~14 lines per direction.
        let sj = m.div_ceil(14).max(1);
        let sk = n.div_ceil(8).max(1);
        let mut js: Vec<usize> = (0..m).step_by(sj).collect();
        if js.last() != Some(&(m - 1)) {
            js.push(m - 1);
        }
        let mut ks: Vec<usize> = (0..n).step_by(sk).collect();
        if ks.last() != Some(&(n - 1)) {
            ks.push(n - 1);
        }
        for (side, color) in [(1.0, FOLD_COLORS[0]), (-1.0, FOLD_COLORS[1])] {
            for &k in &ks {
                let line = (0..m).map(|j| project(side * self.lateral(xi[j * n + k]), self.y_cm[j], self.z_cm[k]));
                chart.draw_series(std::iter::once(PathElement::new(line.collect::<Vec<_>>(), color.stroke_width(1)))).map_err(e)?;
            }
            for &j in &js {
                let line = (0..n).map(|k| project(side * self.lateral(xi[j * n + k]), self.y_cm[j], self.z_cm[k]));
                chart.draw_series(std::iter::once(PathElement::new(line.collect::<Vec<_>>(), color.stroke_width(c.px(1))))).map_err(e)?;
            }
        }
        // Contact: cells where the folds touch, on the midline.
        let contact = (0..m).flat_map(|j| (0..n).map(move |k| (j, k))).filter(|&(j, k)| xi[j * n + k] <= 0.0);
        chart.draw_series(contact.map(|(j, k)| Circle::new(project(0.0, self.y_cm[j], self.z_cm[k]), c.px(2), BLACK.filled()))).map_err(e)?;
        // Orientation: the midline at the superior edge, posterior to anterior.
        let axis = vec![project(0.0, 0.0, self.thickness_cm), project(0.0, self.length_cm, self.thickness_cm)];
        chart.draw_series(std::iter::once(PathElement::new(axis, BLACK.mix(0.4).stroke_width(1)))).map_err(e)?;
        let label = |s: &str, p: (f64, f64)| Text::new(s.to_string(), p, ("sans-serif", c.font(LABEL_PX)).into_font());
        chart.draw_series([label("posterior", project(0.0, 0.0, self.thickness_cm * 1.15)), label("anterior", project(0.0, self.length_cm, self.thickness_cm * 1.15))]).map_err(e)?;
        Ok(())
    }
    fn draw_superior<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, c: &Canvas, idx: usize) -> Result<(), PlotError> {
        let e = PlotError::from_any;
        let (m, n) = self.n();
        let xi = &self.frames_xi_cm[idx];
        let xmax = self.frames_xi_cm.iter().flatten().map(|&v| self.lateral(v)).fold(0.0, f64::max).max(1e-3) * 1.15;
        let mut chart = ChartBuilder::on(area)
            .margin(c.px(6))
            .caption("superior view (projected glottis)", ("sans-serif", c.font(TITLE_PX)))
            .x_label_area_size(c.px(44))
            .y_label_area_size(c.px(64))
            .build_cartesian_2d(-xmax..xmax, 0.0..self.length_cm)
            .map_err(e)?;
        let (xs, ys) = (tick_step_n(-xmax, xmax, 5), tick_step_n(0.0, self.length_cm, 8));
        let (fx, fy) = (move |v: &f64| tick_label(*v, xs), move |v: &f64| tick_label(*v, ys));
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(5)
            .y_labels(8)
            .x_desc(format!("lateral ×{} (cm)", self.lateral_scale))
            .y_desc("y (cm), posterior at 0")
            .label_style(("sans-serif", c.font(LABEL_PX)))
            .axis_desc_style(("sans-serif", c.font(LABEL_PX)))
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .draw()
            .map_err(e)?;
        // Folds (pink tissue) around the opening; the opening is the projected
        // glottis: at each duct the narrowest point over the depth.
        chart.draw_series(std::iter::once(Rectangle::new([(-xmax, 0.0), (xmax, self.length_cm)], RGBColor(245, 200, 200).filled()))).map_err(e)?;
        let opening: Vec<f64> = (0..m).map(|j| (0..n).map(|k| self.lateral(xi[j * n + k])).fold(f64::INFINITY, f64::min)).collect();
        let mut poly: Vec<(f64, f64)> = (0..m).map(|j| (opening[j], self.y_cm[j])).collect();
        poly.extend((0..m).rev().map(|j| (-opening[j], self.y_cm[j])));
        chart.draw_series(std::iter::once(Polygon::new(poly, BLACK.filled()))).map_err(e)?;
        // Superior (z = T) and inferior (z = 0) edges.
        for (k, color) in [(n - 1, FOLD_COLORS[0]), (0, FOLD_COLORS[1])] {
            for side in [1.0, -1.0] {
                let line: Vec<(f64, f64)> = (0..m).map(|j| (side * self.lateral(xi[j * n + k]), self.y_cm[j])).collect();
                chart.draw_series(std::iter::once(PathElement::new(line, color.stroke_width(c.px(1))))).map_err(e)?;
            }
        }
        Ok(())
    }
    fn draw_traces<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, c: &Canvas, idx: usize) -> Result<(), PlotError> {
        let e = PlotError::from_any;
        let areas = area.split_evenly((self.panels.len().max(1), 1));
        let (t0, t1) = (self.t_s.first().copied().unwrap_or(0.0) * 1e3, self.t_s.last().copied().unwrap_or(1.0) * 1e3);
        let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
        let cursor_ms = 1e3 * self.frame_t_s[idx];
        let strip_w = c.px(strip_px(&self.panels.iter().flat_map(|p| p.traces.iter().map(|t| t.label)).collect::<Vec<_>>()));
        for (i, (panel, a)) in self.panels.iter().zip(areas.iter()).enumerate() {
            // The legend goes in a strip right of the traces, off the data;
            // the time axis is named under the last panel only.
            let (a, strip) = a.split_horizontally(a.dim_in_pixel().0.saturating_sub(strip_w));
            let x_desc = if i + 1 == self.panels.len() { "time (ms)" } else { "" };
            let (y0, y1) = range(panel.traces.iter().flat_map(|t| t.values.iter().copied()));
            let mut chart = ChartBuilder::on(&a).margin(c.px(6)).x_label_area_size(c.px(if x_desc.is_empty() { 26 } else { 48 })).y_label_area_size(c.px(84)).build_cartesian_2d(t0..t1, y0..y1).map_err(e)?;
            let (xs, ys) = (tick_step(t0, t1), tick_step_n(y0, y1, 3));
            let (fx, fy) = (move |v: &f64| tick_label(*v, xs), move |v: &f64| tick_label(*v, ys));
            chart
                .configure_mesh()
                .x_labels(10)
                .y_labels(3)
                .max_light_lines(1)
                .x_desc(x_desc)
                .y_desc(panel.y_label)
                .label_style(("sans-serif", c.font(LABEL_PX)))
                .axis_desc_style(("sans-serif", c.font(LABEL_PX)))
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .draw()
                .map_err(e)?;
            let mut entries = Vec::new();
            for (k, tr) in panel.traces.iter().enumerate() {
                let color = TRACE_COLORS[k % TRACE_COLORS.len()];
                let pts = self.t_s.iter().zip(tr.values).map(|(&t, &v)| (t * 1e3, v));
                chart.draw_series(LineSeries::new(pts, color.stroke_width(c.px(1)))).map_err(e)?;
                entries.push((tr.label, color));
                // The cursor's dot: the trace sample nearest the frame time.
                if let Some(i) = (0..self.t_s.len()).min_by(|&a, &b| (self.t_s[a] * 1e3 - cursor_ms).abs().total_cmp(&(self.t_s[b] * 1e3 - cursor_ms).abs())) {
                    chart.draw_series(std::iter::once(Circle::new((self.t_s[i] * 1e3, tr.values[i]), c.px(4), color.filled()))).map_err(e)?;
                }
            }
            chart.draw_series(std::iter::once(PathElement::new(vec![(cursor_ms, y0), (cursor_ms, y1)], BLACK.stroke_width(c.px(1))))).map_err(e)?;
            legend_strip(&strip, c, &entries)?;
        }
        Ok(())
    }
}

/// Writes every frame of `anim` into an animated GIF (looping, `frame_delay_ms`
/// per frame), `width` × `height` px at the canvas's resolution (its path is the GIF's).
pub fn fold_gif(canvas: &Canvas, anim: &FoldAnimation, width: u32, height: u32, frame_delay_ms: u32) -> Result<(), PlotError> {
    ensure_font();
    anim.check()?;
    let root = BitMapBackend::gif(&canvas.path, (canvas.px(width), canvas.px(height)), frame_delay_ms).map_err(PlotError::from_any)?.into_drawing_area();
    for idx in 0..anim.frames_xi_cm.len() {
        anim.draw_frame(&root, canvas, idx)?;
        root.present().map_err(PlotError::from_any)?;
    }
    Ok(())
}

/// Writes frame `idx` of `anim` as a PNG or SVG.
pub fn fold_frame(canvas: &Canvas, anim: &FoldAnimation, idx: usize, width: u32, height: u32) -> Result<(), PlotError> {
    ensure_font();
    anim.check()?;
    if idx >= anim.frames_xi_cm.len() {
        return Err(PlotError(format!("fold animation: frame {idx} of {}", anim.frames_xi_cm.len())));
    }
    render!(canvas, (width, height), draw_one(anim, canvas, idx))
}

fn draw_one<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, anim: &FoldAnimation, c: &Canvas, idx: usize) -> Result<(), PlotError> {
    anim.draw_frame(root, c, idx)
}
