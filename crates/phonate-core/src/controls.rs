//! Contours: a parameter that follows time. A contour is a list of points
//! (t_s, value) and an interpolation between them; before the first point and
//! after the last the value holds. Values are vectors (one number for a scalar
//! field), interpolated element by element. The graph's `controls:` section
//! and `--control NODE.FIELD=FILE.csv` both become a [`Control`]
//! (`graph/controls.rs` checks them); the solver's parameter phase evaluates
//! each at the start of a step and hands changed values to the element
//! (`Element::set_param`).

use serde::{Deserialize, Serialize};

/// How a contour goes from one point to the next.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Interpolation {
    /// Straight lines between the points (the default).
    #[default]
    Linear,
    /// Each point's value holds until the next point.
    Step,
    /// A raised cosine between the points: ½(1 − cos πu) of the way at fraction u,
    /// so the contour's slope is zero at every point (no clicks at onsets).
    Smooth,
}

/// Points (t_s, value) with values of `width` numbers each, stored flat.
#[derive(Clone, Debug, PartialEq)]
pub struct Contour {
    times_s: Vec<f64>,
    values: Vec<f64>,
    width: usize,
    pub interpolation: Interpolation,
}

impl Contour {
    /// `values` holds `times_s.len()` rows of `width` numbers. The caller has
    /// checked that the times are finite and strictly increasing and that
    /// there is at least one point.
    pub fn new(times_s: Vec<f64>, values: Vec<f64>, width: usize, interpolation: Interpolation) -> Contour {
        assert!(!times_s.is_empty() && width > 0 && values.len() == times_s.len() * width, "a contour needs points of one width");
        Contour { times_s, values, width, interpolation }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn times_s(&self) -> &[f64] {
        &self.times_s
    }

    fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.width..(i + 1) * self.width]
    }

    /// The contour's value at `t_s` into `out` (length `width`); allocates nothing.
    pub fn eval_into(&self, t_s: f64, out: &mut [f64]) {
        let n = self.times_s.len();
        // Index of the first point after t: 0 before the first, n after the last.
        let k = self.times_s.partition_point(|&t| t <= t_s);
        if k == 0 {
            out.copy_from_slice(self.row(0));
            return;
        }
        if k == n || self.interpolation == Interpolation::Step {
            out.copy_from_slice(self.row(k - 1));
            return;
        }
        let (t0, t1) = (self.times_s[k - 1], self.times_s[k]);
        let u = (t_s - t0) / (t1 - t0);
        let w = match self.interpolation {
            Interpolation::Smooth => 0.5 * (1.0 - (std::f64::consts::PI * u).cos()),
            _ => u,
        };
        for ((o, a), b) in out.iter_mut().zip(self.row(k - 1)).zip(self.row(k)) {
            // a + w·(b − a) is exact at w = 0; at w = 1 the next segment takes over.
            *o = a + w * (b - a);
        }
    }

    /// Whether the value at `t_s` equals the value at every later time.
    pub fn settled_at(&self, t_s: f64) -> bool {
        t_s >= self.times_s[self.times_s.len() - 1]
    }
}

/// A contour bound to one field of one node (index in graph order).
#[derive(Clone, Debug, PartialEq)]
pub struct Control {
    pub node: usize,
    /// `NODE.FIELD` as the user wrote it.
    pub path: String,
    pub field: String,
    pub contour: Contour,
}

/// A contour from a CSV file: two columns `t_s,value` (an optional header line
/// whose first cell is not a number), one point per line; blank lines and
/// lines starting with `#` are skipped. Errors name the line.
pub fn parse_contour_csv(text: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let (mut times, mut values) = (Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let header = times.is_empty() && cells.first().is_some_and(|c| c.parse::<f64>().is_err());
        if header {
            continue;
        }
        if cells.len() != 2 {
            return Err(format!("line {}: expected two columns `t_s,value`, found {}", i + 1, cells.len()));
        }
        let num = |c: &str, what: &str| c.parse::<f64>().map_err(|_| format!("line {}: {what} `{c}` is not a number", i + 1));
        times.push(num(cells[0], "time")?);
        values.push(num(cells[1], "value")?);
    }
    if times.is_empty() {
        return Err("no points (expected lines `t_s,value`)".into());
    }
    Ok((times, values))
}

/// The first problem with a contour's times: empty, non-finite, or not
/// strictly increasing (1-based point numbers, as a user counts them).
pub fn check_times(times_s: &[f64]) -> Result<(), String> {
    if times_s.is_empty() {
        return Err("a contour needs at least one point".into());
    }
    for (i, &t) in times_s.iter().enumerate() {
        if !t.is_finite() {
            return Err(format!("point {}: the time must be finite, got {t}", i + 1));
        }
        if i > 0 && !(t > times_s[i - 1]) {
            return Err(format!("point {}: times must be strictly increasing ({t} s after {} s)", i + 1, times_s[i - 1]));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(c: &Contour, t: f64) -> Vec<f64> {
        let mut out = vec![0.0; c.width()];
        c.eval_into(t, &mut out);
        out
    }

    #[test]
    fn when_evaluating_each_interpolation_expect_the_closed_forms() {
        let points = || (vec![0.0, 1.0, 3.0], vec![0.0, 10.0, 2.0, 4.0, 2.0, 8.0]);
        let (t, v) = points();
        let lin = Contour::new(t, v, 2, Interpolation::Linear);
        assert_eq!(at(&lin, -1.0), vec![0.0, 10.0], "holds before the first point");
        assert_eq!(at(&lin, 0.5), vec![1.0, 7.0]);
        assert_eq!(at(&lin, 2.0), vec![2.0, 6.0]);
        assert_eq!(at(&lin, 9.0), vec![2.0, 8.0], "holds after the last point");
        let (t, v) = points();
        let step = Contour::new(t, v, 2, Interpolation::Step);
        assert_eq!(at(&step, 0.99), vec![0.0, 10.0]);
        assert_eq!(at(&step, 1.0), vec![2.0, 4.0]);
        let (t, v) = points();
        let smooth = Contour::new(t, v, 2, Interpolation::Smooth);
        // Raised cosine: half way at the midpoint (cos(π/2) rounds to 6e-17),
        // ½(1 − cos(π/4)) at a quarter.
        let h = at(&smooth, 0.5);
        assert!((h[0] - 1.0).abs() < 1e-15 && (h[1] - 7.0).abs() < 1e-15, "{h:?}");
        let w = 0.5 * (1.0 - (std::f64::consts::PI / 4.0).cos());
        let q = at(&smooth, 0.25);
        assert!((q[0] - 2.0 * w).abs() < 1e-15 && (q[1] - (10.0 - 6.0 * w)).abs() < 1e-14, "{q:?}");
        assert!(smooth.settled_at(3.0) && !smooth.settled_at(2.9));
    }

    #[test]
    fn when_reading_a_contour_csv_expect_points_and_located_errors() {
        assert_eq!(parse_contour_csv("t_s,value\n0,1\n0.5, 2\n").unwrap(), (vec![0.0, 0.5], vec![1.0, 2.0]));
        assert_eq!(parse_contour_csv("\u{feff}0,1\n").unwrap(), (vec![0.0], vec![1.0]));
        assert_eq!(parse_contour_csv("0,1\n0.5,x\n").unwrap_err(), "line 2: value `x` is not a number");
        assert_eq!(parse_contour_csv("0,1,2\n").unwrap_err(), "line 1: expected two columns `t_s,value`, found 3");
        assert!(parse_contour_csv("t_s,value\n").is_err());
        assert_eq!(check_times(&[0.0, 0.0]).unwrap_err(), "point 2: times must be strictly increasing (0 s after 0 s)");
        assert!(check_times(&[0.0, f64::NAN]).is_err());
        assert!(check_times(&[]).is_err());
    }
}
