//! Paths walked at exact arc length: a clamped cubic B-spline and its arc-length table.

use glam::DVec2;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};
use crate::spline::BSpline;

/// Abscissae and weights of 8-point Gauss-Legendre quadrature on [-1, 1].
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// Initial sub-intervals of each knot span in the arc-length table; each is then halved
/// until the interpolated parameter is accurate to [`TABLE_TOLERANCE`] in arc length.
const MIN_PER_SPAN: usize = 8;
/// Largest arc-length error of the table's interpolation at a sub-interval's quarter points, m.
const TABLE_TOLERANCE: f64 = 1e-11;
/// Deepest halving of an initial sub-interval.
const MAX_DEPTH: u32 = 16;

/// The arc-length table under construction.
struct Table {
    u: Vec<f64>,
    s: Vec<f64>,
    du: Vec<f64>,
    ddu: Vec<f64>,
}

impl Table {
    /// Appends the node at `u1` (the node at `u0` is the last one), halving the interval
    /// while the quintic interpolation misses the arc length at a quarter point by more than
    /// the tolerance.
    fn refine(
        &mut self,
        spline: &BSpline,
        u0: f64,
        u1: f64,
        depth: u32,
        node: &impl Fn(f64) -> Result<(f64, f64)>,
    ) -> Result<()> {
        let len = gauss_length(spline, u0, u1);
        let (du1, ddu1) = node(u1)?;
        let j = self.u.len() - 1;
        if depth < MAX_DEPTH {
            let (du0, ddu0) = (self.du[j], self.ddu[j]);
            // Probe three interior points: the interpolation error can change sign inside
            // an interval, so a midpoint alone can read zero where the quarters do not.
            let inaccurate = [0.25, 0.5, 0.75].iter().any(|&f| {
                let u = quintic(f, len, [u0, u1], [du0, du1], [ddu0, ddu1]);
                (gauss_length(spline, u0, u) - f * len).abs() > TABLE_TOLERANCE
            });
            if inaccurate {
                let um = 0.5 * (u0 + u1);
                self.refine(spline, u0, um, depth + 1, node)?;
                return self.refine(spline, um, u1, depth + 1, node);
            }
        }
        let s0 = self.s[j];
        self.u.push(u1);
        self.s.push(s0 + len);
        self.du.push(du1);
        self.ddu.push(ddu1);
        Ok(())
    }
}

/// Quintic Hermite interpolation at `t` in [0, 1] over an interval of length `h`.
#[inline(always)]
fn quintic(t: f64, h: f64, y: [f64; 2], dy: [f64; 2], ddy: [f64; 2]) -> f64 {
    let (t2, t3) = (t * t, t * t * t);
    let (t4, t5) = (t3 * t, t3 * t2);
    let h0 = 1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5;
    let h1 = t - 6.0 * t3 + 8.0 * t4 - 3.0 * t5;
    let h2 = 0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5);
    let h3 = 0.5 * (t3 - 2.0 * t4 + t5);
    let h4 = -4.0 * t3 + 7.0 * t4 - 3.0 * t5;
    let h5 = 10.0 * t3 - 15.0 * t4 + 6.0 * t5;
    h0 * y[0] + h5 * y[1] + h * (h1 * dy[0] + h4 * dy[1]) + h * h * (h2 * ddy[0] + h3 * ddy[1])
}

/// How a random training path is drawn (the paper's path randomisation, Sec. 3.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomPathConfig {
    /// Start of the path, world x and y, m.
    pub start: [f64; 2],
    /// Direction from start to end, rad (counter-clockwise from world x).
    pub heading: f64,
    /// Distance between start and end, m (the paper: 10 m).
    pub length: f64,
    /// Number of random control points between start and end (the paper's n = 8).
    pub control_points: usize,
    /// Largest lateral offset of a control point from the start-end line, m.
    pub lateral_spread: f64,
    /// Jitter of the control points along the line, as a fraction of their spacing (0: evenly
    /// spaced, 1: anywhere in their slot).
    pub along_jitter: f64,
}

impl Default for RandomPathConfig {
    fn default() -> Self {
        Self {
            start: [0.0, 0.0],
            heading: 0.0,
            length: 10.0,
            control_points: 8,
            lateral_spread: 2.0,
            along_jitter: 0.5,
        }
    }
}

impl RandomPathConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if !(self.start.iter().all(|v| v.is_finite()) && self.heading.is_finite()) {
            return Err(crate::Error::NonFinite("path.start or path.heading".into()));
        }
        if !(self.length.is_finite() && self.length > 0.0) {
            return Err(invalid(
                "path.length",
                format!("must be finite and positive, got {}", self.length),
            ));
        }
        if !(self.lateral_spread.is_finite() && self.lateral_spread >= 0.0) {
            return Err(invalid(
                "path.lateral_spread",
                format!(
                    "must be finite and non-negative, got {}",
                    self.lateral_spread
                ),
            ));
        }
        if !(0.0..=1.0).contains(&self.along_jitter) {
            return Err(invalid(
                "path.along_jitter",
                format!("must be in [0, 1], got {}", self.along_jitter),
            ));
        }
        if self.control_points > 64 {
            return Err(invalid("path.control_points", "at most 64"));
        }
        Ok(())
    }

    /// Draws the control polygon: start, `control_points` random points in their slots along
    /// the start-end line with uniform lateral offsets, end.
    pub fn sample_waypoints(&self, rng: &mut impl Rng) -> Result<Vec<DVec2>> {
        self.validate()?;
        let start = DVec2::from(self.start);
        let dir = DVec2::from_angle(self.heading);
        let left = dir.perp();
        let n = self.control_points;
        let mut pts = Vec::with_capacity(n + 2);
        pts.push(start);
        for i in 0..n {
            let along =
                (i as f64 + 0.5 + self.along_jitter * (rng.random::<f64>() - 0.5)) / n as f64;
            let lateral = self.lateral_spread * (2.0 * rng.random::<f64>() - 1.0);
            pts.push(start + dir * (along * self.length) + left * lateral);
        }
        pts.push(start + dir * self.length);
        Ok(pts)
    }
}

/// A random path that turns round: `legs` legs, each about `leg_length` long, joined by
/// hairpin turns `turn_width` wide, so that the person walks away from the camera, turns
/// and walks back towards and past it (a deviation from the paper's paths, which never
/// turn by more than their lateral spread allows).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HairpinPathConfig {
    /// Start of the path, world x and y, m.
    pub start: [f64; 2],
    /// Mean direction of the first leg, rad (counter-clockwise from world x).
    pub heading: f64,
    /// The first leg's direction is uniform within `heading +- heading_spread`, rad.
    pub heading_spread: f64,
    /// Each leg's length is uniform in `[low, high]`, m.
    pub leg_length: [f64; 2],
    /// Number of legs (2: out and back).
    pub legs: usize,
    /// Distance between the legs of a hairpin, m.
    pub turn_width: f64,
    /// Largest lateral offset of a leg's midpoint, m.
    pub lateral_jitter: f64,
}

impl Default for HairpinPathConfig {
    fn default() -> Self {
        Self {
            start: [0.0, 0.0],
            heading: 0.0,
            heading_spread: 0.5,
            leg_length: [6.0, 12.0],
            legs: 2,
            turn_width: 1.5,
            lateral_jitter: 0.5,
        }
    }
}

impl HairpinPathConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if !(self.start.iter().all(|v| v.is_finite())
            && self.heading.is_finite()
            && self.heading_spread.is_finite())
        {
            return Err(crate::Error::NonFinite(
                "path.start, path.heading or path.heading_spread".into(),
            ));
        }
        let [lo, hi] = self.leg_length;
        if !(lo.is_finite() && hi.is_finite() && 0.5 <= lo && lo <= hi) {
            return Err(invalid(
                "path.leg_length",
                format!("need 0.5 <= low <= high, got [{lo}, {hi}]"),
            ));
        }
        if !(2..=16).contains(&self.legs) {
            return Err(invalid(
                "path.legs",
                format!("must be in 2..=16, got {}", self.legs),
            ));
        }
        if !(self.turn_width.is_finite() && self.turn_width >= 0.2) {
            return Err(invalid(
                "path.turn_width",
                format!("must be finite and at least 0.2 m, got {}", self.turn_width),
            ));
        }
        if !(self.lateral_jitter.is_finite() && self.lateral_jitter >= 0.0) {
            return Err(invalid(
                "path.lateral_jitter",
                format!(
                    "must be finite and non-negative, got {}",
                    self.lateral_jitter
                ),
            ));
        }
        Ok(())
    }

    /// Draws the control polygon: per leg a jittered midpoint and its end, and between two
    /// legs the apex of the hairpin, all on one side (drawn per episode).
    pub fn sample_waypoints(&self, rng: &mut impl Rng) -> Result<Vec<DVec2>> {
        self.validate()?;
        let mut p = DVec2::from(self.start);
        let mut dir = DVec2::from_angle(
            self.heading + self.heading_spread * (2.0 * rng.random::<f64>() - 1.0),
        );
        let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
        let [lo, hi] = self.leg_length;
        let w = self.turn_width;
        let mut pts = vec![p];
        for leg in 0..self.legs {
            let len = lo + (hi - lo) * rng.random::<f64>();
            let left = dir.perp() * side;
            let jitter = self.lateral_jitter * (2.0 * rng.random::<f64>() - 1.0);
            pts.push(p + dir * (0.5 * len) + left * jitter);
            let end = p + dir * len;
            pts.push(end);
            if leg + 1 < self.legs {
                pts.push(end + dir * (0.5 * w) + left * (0.5 * w));
                p = end + left * w;
                pts.push(p);
                dir = -dir;
            }
        }
        Ok(pts)
    }

    /// The farthest any path it draws can get from its start, m:
    /// [`reach_along`](Self::reach_along) plus the legs' sideways offsets and jitter (the
    /// spline stays in the hull of its control polygon).
    pub fn reach(&self) -> f64 {
        self.reach_along() + self.lateral_jitter + self.legs as f64 * self.turn_width
    }

    /// The farthest any path it draws can get along the first leg's direction (either
    /// way), m: legs alternate direction and differ in length, so each later forward leg
    /// can gain up to `leg_length[1] - leg_length[0]` on the first; plus half a turn.
    pub fn reach_along(&self) -> f64 {
        let [lo, hi] = self.leg_length;
        let later_forward = self.legs.div_ceil(2).saturating_sub(1) as f64;
        hi + later_forward * (hi - lo) + 0.5 * self.turn_width
    }
}

/// A smooth path parameterised by arc length.
#[derive(Debug, Clone)]
pub struct Path {
    spline: BSpline,
    /// Table nodes: spline parameter, arc length, `du/ds` and `d2u/ds2` at each node.
    u: Vec<f64>,
    s: Vec<f64>,
    du: Vec<f64>,
    ddu: Vec<f64>,
}

impl Path {
    /// The clamped B-spline with `waypoints` as its control polygon: it starts at the first
    /// waypoint, ends at the last, and is pulled towards the others.
    pub fn from_waypoints(waypoints: &[DVec2]) -> Result<Self> {
        let spline = BSpline::clamped(waypoints)?;
        let mut t = Table {
            u: vec![0.0],
            s: vec![0.0],
            du: Vec::new(),
            ddu: Vec::new(),
        };
        let node = |u: f64| -> Result<(f64, f64)> {
            let v = spline.derivative(u).length();
            if v.is_nan() || v <= 1e-9 {
                return Err(invalid(
                    "waypoints",
                    "the path has a cusp (zero speed); move the waypoints apart",
                ));
            }
            Ok((1.0 / v, second_param_derivative(&spline, u)))
        };
        let (du0, ddu0) = node(0.0)?;
        t.du.push(du0);
        t.ddu.push(ddu0);
        let breaks = spline.breakpoints();
        for w in breaks.windows(2) {
            let (a, b) = (w[0], w[1]);
            for j in 0..MIN_PER_SPAN {
                let u0 = a + (b - a) * j as f64 / MIN_PER_SPAN as f64;
                let u1 = if j + 1 == MIN_PER_SPAN {
                    b
                } else {
                    a + (b - a) * (j + 1) as f64 / MIN_PER_SPAN as f64
                };
                t.refine(&spline, u0, u1, 0, &node)?;
            }
        }
        Ok(Self {
            spline,
            u: t.u,
            s: t.s,
            du: t.du,
            ddu: t.ddu,
        })
    }

    /// A random path drawn with `config` (see [`RandomPathConfig::sample_waypoints`]).
    pub fn random(config: &RandomPathConfig, rng: &mut impl Rng) -> Result<Self> {
        Self::from_waypoints(&config.sample_waypoints(rng)?)
    }

    /// The underlying spline.
    pub fn spline(&self) -> &BSpline {
        &self.spline
    }

    /// Total arc length, m.
    pub fn length(&self) -> f64 {
        self.s[self.s.len() - 1]
    }

    /// First point.
    pub fn start(&self) -> DVec2 {
        self.spline.point(0.0)
    }

    /// Last point.
    pub fn end(&self) -> DVec2 {
        self.spline.point(1.0)
    }

    /// The table index `j` with `s[j] <= s < s[j+1]`, searching forward from `hint`.
    #[inline]
    pub fn locate(&self, s: f64, hint: usize) -> usize {
        let last = self.s.len() - 2;
        let mut j = hint.min(last);
        if self.s[j] > s {
            return self
                .s
                .partition_point(|&x| x <= s)
                .saturating_sub(1)
                .min(last);
        }
        while j < last && self.s[j + 1] <= s {
            j += 1;
        }
        j
    }

    /// The spline parameter at arc length `s` (clamped to `[0, length]`), using the table
    /// index `j` from [`Path::locate`]: quintic Hermite interpolation of `u(s)` with
    /// `du/ds = 1 / |p'|` and `d2u/ds2 = -(p' . p'') / |p'|^4` at the nodes (error of order
    /// `h^6` for node spacing `h`).
    #[inline]
    pub fn param_at(&self, s: f64, j: usize) -> f64 {
        let (s0, s1) = (self.s[j], self.s[j + 1]);
        let h = s1 - s0;
        let t = ((s - s0) / h).clamp(0.0, 1.0);
        quintic(
            t,
            h,
            [self.u[j], self.u[j + 1]],
            [self.du[j], self.du[j + 1]],
            [self.ddu[j], self.ddu[j + 1]],
        )
    }

    /// Point and unit tangent at arc length `s` (m).
    pub fn at(&self, s: f64) -> (DVec2, DVec2) {
        let j = self.locate(s, 0);
        let u = self.param_at(s, j);
        (self.spline.point(u), self.spline.derivative(u).normalize())
    }

    /// Arc length between parameters `u0 < u1` by adaptive Gauss-Legendre quadrature,
    /// independent of the table (for validation).
    pub fn arc_length_between(&self, u0: f64, u1: f64) -> f64 {
        let breaks = self.spline.breakpoints();
        let mut total = 0.0;
        // Integrate span by span (the integrand is smooth inside a span), 64 pieces each.
        for w in breaks.windows(2) {
            let (a, b) = (w[0].max(u0), w[1].min(u1));
            if b <= a {
                continue;
            }
            for k in 0..64 {
                let lo = a + (b - a) * k as f64 / 64.0;
                let hi = a + (b - a) * (k + 1) as f64 / 64.0;
                total += gauss_length(&self.spline, lo, hi);
            }
        }
        total
    }

    /// Points sampled every `step` metres, for plots.
    pub fn polyline(&self, step: f64) -> Vec<DVec2> {
        let n = (self.length() / step).ceil().max(1.0) as usize;
        (0..=n)
            .map(|i| self.at(self.length() * i as f64 / n as f64).0)
            .collect()
    }
}

/// `d2u/ds2 = -(p' . p'') / |p'|^4` at `u`.
fn second_param_derivative(spline: &BSpline, u: f64) -> f64 {
    let d = spline.derivative(u);
    let dd = spline.second_derivative(u);
    -d.dot(dd) / d.length_squared().powi(2)
}

/// Length of the spline between `a` and `b` by 8-point Gauss-Legendre quadrature.
fn gauss_length(spline: &BSpline, a: f64, b: f64) -> f64 {
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    GL8.iter()
        .map(|(x, w)| w * spline.derivative(mid + half * x).length())
        .sum::<f64>()
        * half
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_straight_path_has_its_chord_length() {
        let p = Path::from_waypoints(&[DVec2::ZERO, DVec2::new(4.0, 0.0), DVec2::new(10.0, 0.0)])
            .unwrap();
        assert!((p.length() - 10.0).abs() < 1e-12);
        let (pt, tan) = p.at(3.3);
        assert!((pt - DVec2::new(3.3, 0.0)).length() < 1e-9, "{pt}");
        assert!((tan - DVec2::X).length() < 1e-12);
    }

    #[test]
    fn the_table_inverse_is_accurate() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let p = Path::random(&RandomPathConfig::default(), &mut rng).unwrap();
        let mut j = 0;
        let mut max_err: f64 = 0.0;
        for i in 0..=1000 {
            let s = p.length() * i as f64 / 1000.0;
            j = p.locate(s, j);
            let u = p.param_at(s, j);
            let exact = p.arc_length_between(0.0, u);
            max_err = max_err.max((exact - s).abs());
        }
        assert!(max_err < 1e-10, "largest arc-length error {max_err}");
    }
}
