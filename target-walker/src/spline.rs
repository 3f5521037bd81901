//! Clamped B-splines in the plane: evaluation and derivatives by de Boor's algorithm.

use glam::DVec2;

use crate::error::{Error, Result};

/// A clamped, uniform B-spline of degree `min(3, n - 1)` through its first and last
/// control points. Cubic splines (four or more control points) are C2-continuous.
#[derive(Debug, Clone, PartialEq)]
pub struct BSpline {
    degree: usize,
    knots: Vec<f64>,
    /// Control points of the curve, its first and its second derivative.
    ctrl: [Vec<DVec2>; 3],
    /// Start parameter of each span and its power-basis polynomial `sum c_k (u - a)^k`:
    /// evaluation is a span lookup and Horner's rule instead of de Boor's recursion.
    span_start: Vec<f64>,
    poly: Vec<[DVec2; 4]>,
}

impl BSpline {
    /// A clamped spline through `points[0]` and `points[n-1]` with the points as its control
    /// polygon, parameter `u` in `[0, 1]`.
    pub fn clamped(points: &[DVec2]) -> Result<Self> {
        let n = points.len();
        if n < 2 {
            return Err(Error::TooFewWaypoints(n));
        }
        for (i, p) in points.iter().enumerate() {
            if !p.is_finite() {
                return Err(Error::NonFinite(format!("waypoint {i}")));
            }
        }
        for i in 0..n - 1 {
            if points[i].distance(points[i + 1]) < 1e-9 {
                return Err(Error::DuplicateWaypoint(i));
            }
        }
        let p = 3.min(n - 1);
        // Clamped uniform knots: p+1 zeros, n-p-1 interior knots, p+1 ones.
        let interior = n - p - 1;
        let mut knots = vec![0.0; p + 1];
        for i in 1..=interior {
            knots.push(i as f64 / (interior + 1) as f64);
        }
        knots.extend(std::iter::repeat_n(1.0, p + 1));
        let d1 = derivative_points(points, &knots, p);
        let d2 = if p >= 2 {
            derivative_points(&d1, &knots[1..knots.len() - 1], p - 1)
        } else {
            vec![DVec2::ZERO]
        };
        let mut spline = Self {
            degree: p,
            knots,
            ctrl: [points.to_vec(), d1, d2],
            span_start: Vec::new(),
            poly: Vec::new(),
        };
        let breaks = spline.breakpoints();
        for w in breaks.windows(2) {
            let (a, b) = (w[0], w[1]);
            let m = 0.5 * (a + b);
            // Taylor coefficients at the span's start; the third derivative is constant in
            // the span, so the slope of the (linear) second derivative gives it exactly.
            let (p0, d1a, d2a, d2m) = (
                spline.eval(0, a),
                spline.eval(1, a),
                spline.second_derivative_de_boor(a),
                spline.second_derivative_de_boor(m),
            );
            let d3 = (d2m - d2a) / (m - a);
            spline.span_start.push(a);
            spline.poly.push([p0, d1a, d2a * 0.5, d3 / 6.0]);
        }
        Ok(spline)
    }

    fn second_derivative_de_boor(&self, u: f64) -> DVec2 {
        if self.degree < 2 {
            DVec2::ZERO
        } else {
            self.eval(2, u)
        }
    }

    /// The span index and local coordinate `u - a` of parameter `u` (clamped to [0, 1]).
    #[inline(always)]
    fn local(&self, u: f64) -> (usize, f64) {
        let u = u.clamp(0.0, 1.0);
        let n = self.span_start.len();
        let mut k = 0;
        while k + 1 < n && u >= self.span_start[k + 1] {
            k += 1;
        }
        (k, u - self.span_start[k])
    }

    /// Position, first and second derivative at `u` in one span lookup.
    #[inline]
    pub fn eval_all(&self, u: f64) -> (DVec2, DVec2, DVec2) {
        let (k, x) = self.local(u);
        let [c0, c1, c2, c3] = self.poly[k];
        let p = c0 + x * (c1 + x * (c2 + x * c3));
        let d = c1 + x * (2.0 * c2 + x * (3.0 * c3));
        let dd = 2.0 * c2 + x * (6.0 * c3);
        (p, d, dd)
    }

    /// The degree (3 for four or more control points).
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The knot vector.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The control points.
    pub fn control_points(&self) -> &[DVec2] {
        &self.ctrl[0]
    }

    /// The distinct knot values: the spans' boundaries, from 0 to 1.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self.knots.clone();
        b.dedup();
        b
    }

    /// The position at parameter `u` (clamped to `[0, 1]`).
    #[inline]
    pub fn point(&self, u: f64) -> DVec2 {
        let (k, x) = self.local(u);
        let [c0, c1, c2, c3] = self.poly[k];
        c0 + x * (c1 + x * (c2 + x * c3))
    }

    /// The first derivative `dp/du`.
    #[inline]
    pub fn derivative(&self, u: f64) -> DVec2 {
        let (k, x) = self.local(u);
        let [_, c1, c2, c3] = self.poly[k];
        c1 + x * (2.0 * c2 + x * (3.0 * c3))
    }

    /// The second derivative `d2p/du2`.
    #[inline]
    pub fn second_derivative(&self, u: f64) -> DVec2 {
        let (k, x) = self.local(u);
        let [_, _, c2, c3] = self.poly[k];
        2.0 * c2 + x * (6.0 * c3)
    }

    /// The position by de Boor's algorithm on the control points (the reference for the
    /// power-basis evaluation).
    pub fn point_de_boor(&self, u: f64) -> DVec2 {
        self.eval(0, u)
    }

    /// Curvature (1/m, positive turning left) at `u`.
    pub fn curvature(&self, u: f64) -> f64 {
        let d = self.derivative(u);
        let dd = self.second_derivative(u);
        d.perp_dot(dd) / d.length().powi(3)
    }

    /// de Boor evaluation of derivative `order` (its control points and knots trimmed).
    #[inline]
    fn eval(&self, order: usize, u: f64) -> DVec2 {
        let p = self.degree - order;
        let ctrl = &self.ctrl[order];
        let knots = &self.knots[order..self.knots.len() - order];
        if p == 0 {
            let k = span(knots, 0, ctrl.len(), u);
            return ctrl[k];
        }
        let u = u.clamp(0.0, 1.0);
        let k = span(knots, p, ctrl.len(), u);
        let mut d = [DVec2::ZERO; 4];
        d[..=p].copy_from_slice(&ctrl[k - p..=k]);
        for r in 1..=p {
            for j in (r..=p).rev() {
                let i = k - p + j;
                let denom = knots[i + p + 1 - r] - knots[i];
                let a = if denom > 0.0 {
                    (u - knots[i]) / denom
                } else {
                    0.0
                };
                d[j] = d[j - 1] * (1.0 - a) + d[j] * a;
            }
        }
        d[p]
    }
}

/// The knot span index `k` with `knots[k] <= u < knots[k+1]` (the last span for u = 1).
#[inline]
fn span(knots: &[f64], p: usize, n_ctrl: usize, u: f64) -> usize {
    let hi = n_ctrl - 1;
    if u >= knots[hi + 1] {
        return hi;
    }
    // Few knots: a linear scan beats a binary search.
    let mut k = p;
    while k < hi && u >= knots[k + 1] {
        k += 1;
    }
    k
}

/// Control points of the derivative of a degree-`p` spline.
fn derivative_points(points: &[DVec2], knots: &[f64], p: usize) -> Vec<DVec2> {
    (0..points.len() - 1)
        .map(|i| {
            let denom = knots[i + p + 1] - knots[i + 1];
            (points[i + 1] - points[i]) * (p as f64 / denom)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts() -> Vec<DVec2> {
        vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 2.0),
            DVec2::new(3.0, -1.0),
            DVec2::new(4.0, 1.0),
            DVec2::new(6.0, 0.0),
        ]
    }

    #[test]
    fn clamped_ends_interpolate() {
        let s = BSpline::clamped(&pts()).unwrap();
        assert!((s.point(0.0) - pts()[0]).length() < 1e-15);
        assert!((s.point(1.0) - pts()[4]).length() < 1e-15);
        // End tangents point along the first and last legs of the polygon.
        assert!(
            s.derivative(0.0)
                .normalize()
                .dot((pts()[1] - pts()[0]).normalize())
                > 1.0 - 1e-12
        );
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let s = BSpline::clamped(&pts()).unwrap();
        let h = 1e-6;
        for i in 1..20 {
            let u = i as f64 / 20.0;
            let fd = (s.point(u + h) - s.point(u - h)) / (2.0 * h);
            assert!((fd - s.derivative(u)).length() < 1e-6, "u={u}");
            let fd2 = (s.derivative(u + h) - s.derivative(u - h)) / (2.0 * h);
            assert!((fd2 - s.second_derivative(u)).length() < 1e-4, "u={u}");
        }
    }

    #[test]
    fn power_basis_matches_de_boor() {
        let s = BSpline::clamped(&pts()).unwrap();
        for i in 0..=200 {
            let u = i as f64 / 200.0;
            assert!((s.point(u) - s.point_de_boor(u)).length() < 1e-12, "u={u}");
            assert!((s.derivative(u) - s.eval(1, u)).length() < 1e-10, "u={u}");
        }
    }

    #[test]
    fn two_points_make_a_line() {
        let s = BSpline::clamped(&[DVec2::ZERO, DVec2::new(10.0, 0.0)]).unwrap();
        assert_eq!(s.degree(), 1);
        assert!((s.point(0.25) - DVec2::new(2.5, 0.0)).length() < 1e-12);
    }

    #[test]
    fn bad_input_is_rejected() {
        assert!(matches!(
            BSpline::clamped(&[DVec2::ZERO]),
            Err(Error::TooFewWaypoints(1))
        ));
        assert!(matches!(
            BSpline::clamped(&[DVec2::ZERO, DVec2::ZERO, DVec2::ONE]),
            Err(Error::DuplicateWaypoint(0))
        ));
        assert!(matches!(
            BSpline::clamped(&[DVec2::ZERO, DVec2::new(f64::NAN, 0.0)]),
            Err(Error::NonFinite(_))
        ));
    }
}
