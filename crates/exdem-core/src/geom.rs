//! Plane vectors in the x–z plane as `[x, z]`, and rigid segment walls.

pub type Vec2 = [f64; 2];

#[inline]
pub fn sub(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}
#[inline]
pub fn add(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] + b[0], a[1] + b[1]]
}
#[inline]
pub fn scale(a: Vec2, s: f64) -> Vec2 {
    [a[0] * s, a[1] * s]
}
#[inline]
pub fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
#[inline]
pub fn norm(a: Vec2) -> f64 {
    dot(a, a).sqrt()
}
/// Unit normal n turned +90° (x towards z): the tangent t = (−n_z, n_x), so n × t = +1.
#[inline]
pub fn perp(n: Vec2) -> Vec2 {
    [-n[1], n[0]]
}

/// A rigid segment wall: infinite mass, optionally translating at a constant velocity.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wall {
    pub name: String,
    pub a: Vec2,
    pub b: Vec2,
    pub material: usize,
    pub velocity: Vec2,
    /// Inactive walls exert no force (a stage may remove a wall, e.g. a gate).
    pub active: bool,
}

impl Wall {
    /// Closest point of the segment to p.
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        let ab = sub(self.b, self.a);
        let len2 = dot(ab, ab);
        let s = if len2 > 0.0 { (dot(sub(p, self.a), ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
        add(self.a, scale(ab, s))
    }

    pub fn length(&self) -> f64 {
        norm(sub(self.b, self.a))
    }

    /// Length shared by two collinear overlapping walls (0 when they do not overlap along a line).
    pub fn collinear_overlap(&self, other: &Wall) -> f64 {
        let ab = sub(self.b, self.a);
        let len = norm(ab);
        if len == 0.0 {
            return 0.0;
        }
        let u = scale(ab, 1.0 / len);
        let n = perp(u);
        let tol = 1e-9 * len.max(other.length());
        let da = dot(sub(other.a, self.a), n);
        let db = dot(sub(other.b, self.a), n);
        if da.abs() > tol || db.abs() > tol {
            return 0.0;
        }
        let (s0, s1) = {
            let p = dot(sub(other.a, self.a), u);
            let q = dot(sub(other.b, self.a), u);
            (p.min(q), p.max(q))
        };
        (s1.min(len) - s0.max(0.0)).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(a: Vec2, b: Vec2) -> Wall {
        Wall { name: "w".into(), a, b, material: 0, velocity: [0.0; 2], active: true }
    }

    #[test]
    fn closest_point_clamps_to_the_ends() {
        let w = wall([0.0, 0.0], [2.0, 0.0]);
        assert_eq!(w.closest_point([1.0, 3.0]), [1.0, 0.0]);
        assert_eq!(w.closest_point([-1.0, 1.0]), [0.0, 0.0]);
        assert_eq!(w.closest_point([5.0, -1.0]), [2.0, 0.0]);
    }

    #[test]
    fn collinear_overlap_measures_shared_length() {
        let w = wall([0.0, 0.0], [2.0, 0.0]);
        assert!((w.collinear_overlap(&wall([1.5, 0.0], [3.0, 0.0])) - 0.5).abs() < 1e-12);
        assert_eq!(w.collinear_overlap(&wall([2.0, 0.0], [3.0, 0.0])), 0.0);
        assert_eq!(w.collinear_overlap(&wall([0.0, 1.0], [2.0, 1.0])), 0.0);
        assert_eq!(w.collinear_overlap(&wall([1.0, -1.0], [1.0, 1.0])), 0.0);
    }
}
