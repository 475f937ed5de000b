//! Contact detection: a uniform cell list finds candidate pairs; a Verlet list with a skin keeps them
//! until some element has moved more than half the skin since the last build.

use crate::geom::{dot, norm, sub, Vec2, Wall};

/// All pairs (i < j) whose surface gap is ≤ `margin(r_i, r_j)`, found with a cell list. Sorted.
pub fn pairs_within(position: &[Vec2], radius: &[f64], margin: impl Fn(f64, f64) -> f64) -> Vec<[u32; 2]> {
    let n = position.len();
    if n < 2 {
        return Vec::new();
    }
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let mmax = margin(rmax, rmax).max(0.0);
    let cell = (2.0 * rmax + mmax).max(f64::MIN_POSITIVE);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in position {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    // Capped before the cast: an element flung to infinity (an unstable step, caught after it)
    // must not wrap the count to zero cells.
    let dims = [0, 1].map(|d| ((hi[d] - lo[d]) / cell).floor().clamp(0.0, ((1 << 20) - 1) as f64) as usize + 1);
    let key = |p: Vec2| {
        let c = [0, 1].map(|d| (((p[d] - lo[d]) / cell) as usize).min(dims[d] - 1));
        (c[0], c[1])
    };
    // Counting sort of elements into cells: `start[c]..start[c+1]` indexes `sorted`.
    let ncell = dims[0] * dims[1];
    let mut start = vec![0usize; ncell + 1];
    let cells: Vec<(usize, usize)> = position.iter().map(|&p| key(p)).collect();
    for &(cx, cz) in &cells {
        start[cz * dims[0] + cx + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut sorted = vec![0u32; n];
    for (i, &(cx, cz)) in cells.iter().enumerate() {
        let c = cz * dims[0] + cx;
        sorted[fill[c]] = i as u32;
        fill[c] += 1;
    }
    let mut pairs = Vec::new();
    for (i, &(cx, cz)) in cells.iter().enumerate() {
        for nz in cz.saturating_sub(1)..=(cz + 1).min(dims[1] - 1) {
            for nx in cx.saturating_sub(1)..=(cx + 1).min(dims[0] - 1) {
                let c = nz * dims[0] + nx;
                for &j in &sorted[start[c]..start[c + 1]] {
                    let j = j as usize;
                    if j <= i {
                        continue;
                    }
                    let gap = norm(sub(position[j], position[i])) - radius[i] - radius[j];
                    if gap <= margin(radius[i], radius[j]) {
                        pairs.push([i as u32, j as u32]);
                    }
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

/// Distance from p to a wall segment.
pub fn wall_distance(wall: &Wall, p: Vec2) -> f64 {
    norm(sub(p, wall.closest_point(p)))
}

/// Candidate disc–disc and disc–wall pairs, valid until an element moves more than skin/2.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct VerletList {
    pub skin: f64,
    pub pairs: Vec<[u32; 2]>,
    /// (wall, element), sorted.
    pub wall_pairs: Vec<[u32; 2]>,
    anchor: Vec<Vec2>,
    wall_anchor: Vec<Vec2>,
    pub builds: u64,
}

impl VerletList {
    pub fn new(skin: f64) -> VerletList {
        VerletList { skin, ..Default::default() }
    }

    /// Whether some element (or wall) moved more than half the skin since the last build.
    pub fn is_stale(&self, position: &[Vec2], walls: &[Wall]) -> bool {
        let half2 = 0.25 * self.skin * self.skin;
        let moved = |p: &Vec2, q: &Vec2| {
            let d = sub(*p, *q);
            dot(d, d) > half2
        };
        self.anchor.len() != position.len()
            || self.wall_anchor.len() != walls.len()
            || position.iter().zip(&self.anchor).any(|(p, q)| moved(p, q))
            || walls.iter().zip(&self.wall_anchor).any(|(w, q)| moved(&w.a, q))
    }

    /// Rebuild the candidate pairs from the current positions.
    pub fn rebuild(&mut self, position: &[Vec2], radius: &[f64], walls: &[Wall]) {
        let skin = self.skin;
        self.pairs = pairs_within(position, radius, |_, _| skin);
        self.wall_pairs.clear();
        for (w, wall) in walls.iter().enumerate() {
            if !wall.active {
                continue;
            }
            for (i, &p) in position.iter().enumerate() {
                if wall_distance(wall, p) - radius[i] <= skin {
                    self.wall_pairs.push([w as u32, i as u32]);
                }
            }
        }
        self.anchor = position.to_vec();
        self.wall_anchor = walls.iter().map(|w| w.a).collect();
        self.builds += 1;
    }

    /// Rebuild if stale; returns whether it rebuilt.
    pub fn update(&mut self, position: &[Vec2], radius: &[f64], walls: &[Wall]) -> bool {
        let stale = self.is_stale(position, walls);
        if stale {
            self.rebuild(position, radius, walls);
        }
        stale
    }

    /// Forget the anchors so that the next update rebuilds (e.g. after walls were switched on or off).
    pub fn invalidate(&mut self) {
        self.anchor.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_list_finds_the_same_pairs_as_brute_force() {
        // A deterministic scatter of discs of mixed sizes.
        let mut s = 12345u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 400;
        let pos: Vec<Vec2> = (0..n).map(|_| [rnd() * 10.0, rnd() * 7.0]).collect();
        let rad: Vec<f64> = (0..n).map(|_| 0.05 + 0.2 * rnd()).collect();
        let fast = pairs_within(&pos, &rad, |a, b| 0.1 * (a + b));
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if norm(sub(pos[j], pos[i])) - rad[i] - rad[j] <= 0.1 * (rad[i] + rad[j]) {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        assert!(!brute.is_empty());
        assert_eq!(fast, brute);
    }

    #[test]
    fn verlet_list_rebuilds_only_after_half_skin() {
        let mut pos = vec![[0.0, 0.0], [2.05, 0.0]];
        let rad = vec![1.0, 1.0];
        let mut list = VerletList::new(0.1);
        assert!(list.update(&pos, &rad, &[]));
        assert_eq!(list.pairs, vec![[0, 1]]);
        pos[0][0] += 0.04;
        assert!(!list.update(&pos, &rad, &[]));
        pos[0][0] += 0.02;
        assert!(list.update(&pos, &rad, &[]));
    }
}
