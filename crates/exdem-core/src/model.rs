//! The model: elements as structure-of-arrays, named groups, links in CSR form, walls, materials.

use crate::error::{Error, Result};
use crate::geom::{norm, sub, Vec2, Wall};
use crate::material::{Material, Plane};

/// Bit flags of prescribed degrees of freedom.
pub mod dof {
    pub const X: u8 = 1;
    pub const Z: u8 = 2;
    pub const ROT: u8 = 4;
}

/// Rigid discs of unit depth, one entry per element in every array.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Elements {
    /// Reference centre X_i (m).
    pub reference: Vec<Vec2>,
    /// Current centre x_i (m).
    pub position: Vec<Vec2>,
    pub velocity: Vec<Vec2>,
    /// Rotation ω_i (rad, counter-clockwise with x right and z up).
    pub rotation: Vec<f64>,
    pub angular_velocity: Vec<f64>,
    pub radius: Vec<f64>,
    /// Tributary area A_i (m²): mass = ρ A_i l.
    pub area: Vec<f64>,
    pub mass: Vec<f64>,
    /// Rotational inertia I_i = ½ m_i r_i².
    pub inertia: Vec<f64>,
    pub material: Vec<u32>,
    /// Index of the region (packing) the element came from.
    pub region: Vec<u32>,
    /// Prescribed degrees of freedom, `dof::X | dof::Z | dof::ROT`.
    pub prescribed: Vec<u8>,
    /// A node of an embedded bar (`laws::embedded_bars`): it moves like any element but takes no
    /// contact, no link and no cell of the packing.
    pub bar_node: Vec<bool>,
}

impl Elements {
    pub fn len(&self) -> usize {
        self.radius.len()
    }

    pub fn is_empty(&self) -> bool {
        self.radius.is_empty()
    }

    /// Append one element at rest at its reference position.
    pub fn push(&mut self, centre: Vec2, radius: f64, area: f64, material: u32, region: u32, density: f64, depth: f64) {
        let mass = density * area * depth;
        self.reference.push(centre);
        self.position.push(centre);
        self.velocity.push([0.0; 2]);
        self.rotation.push(0.0);
        self.angular_velocity.push(0.0);
        self.radius.push(radius);
        self.area.push(area);
        self.mass.push(mass);
        self.inertia.push(0.5 * mass * radius * radius);
        self.material.push(material);
        self.region.push(region);
        self.prescribed.push(0);
        self.bar_node.push(false);
    }

    pub fn displacement(&self, i: usize) -> Vec2 {
        sub(self.position[i], self.reference[i])
    }
}

/// Named sets of elements, for boundary conditions and sensors.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Groups {
    pub names: Vec<String>,
    pub members: Vec<Vec<u32>>,
}

impl Groups {
    pub fn add(&mut self, name: &str, members: Vec<u32>) -> Result<()> {
        if self.index(name).is_some() {
            return Err(Error::input(format!("group[{name}].name"), name, "group names must be unique"));
        }
        self.names.push(name.to_string());
        self.members.push(members);
        Ok(())
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    pub fn get(&self, name: &str) -> Option<&[u32]> {
        self.index(name).map(|i| self.members[i].as_slice())
    }
}

/// State of a link between two elements (used by the continuum laws).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum LinkState {
    Intact = 0,
    Damaged = 1,
    Broken = 2,
}

/// Why a link broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum FailureMode {
    Tension = 1,
    Shear = 2,
}

/// Links between neighbouring elements made at set-up, in CSR form: the neighbours of element i are
/// `neighbour[offset[i]..offset[i+1]]`, and `link[k]` is the index of that pair in the pair arrays.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Links {
    /// Pairs (i, j), i < j, sorted.
    pub pairs: Vec<[u32; 2]>,
    /// Reference centre distance |X_j − X_i| (m).
    pub length: Vec<f64>,
    /// Section (tributary width) w_ij (m): the face a link stands for, 2 r_i r_j/(r_i + r_j) · 2/√3,
    /// which is the shared edge of the two power cells in a regular hexagonal packing.
    pub section: Vec<f64>,
    pub state: Vec<LinkState>,
    /// How and when each broken link failed (mode 0 while not broken).
    pub failure_mode: Vec<u8>,
    pub failure_time: Vec<f64>,
    pub offset: Vec<u32>,
    pub neighbour: Vec<u32>,
    pub link: Vec<u32>,
}

impl Links {
    /// Link every pair whose surface gap at the reference position is ≤ `gap_tolerance`·(r_i + r_j).
    pub fn build(elements: &Elements, gap_tolerance: f64) -> Links {
        let pairs = crate::contact::pairs_within(&elements.reference, &elements.radius, |ri, rj| gap_tolerance * (ri + rj));
        Links::from_pairs(elements, pairs)
    }

    /// Link every pair whose power cells share a face (crate::power): a continuum's links,
    /// independent of the gaps of a random packing.
    pub fn power(elements: &Elements) -> Links {
        Links::from_pairs(elements, crate::power::neighbours(elements, &vec![true; elements.len()]))
    }

    pub fn from_pairs(elements: &Elements, mut pairs: Vec<[u32; 2]>) -> Links {
        pairs.sort_unstable();
        let n = elements.len();
        let length = pairs
            .iter()
            .map(|&[i, j]| norm(sub(elements.reference[j as usize], elements.reference[i as usize])))
            .collect();
        let section = pairs
            .iter()
            .map(|&[i, j]| {
                let (ri, rj) = (elements.radius[i as usize], elements.radius[j as usize]);
                4.0 * ri * rj / ((ri + rj) * 3f64.sqrt())
            })
            .collect();
        let mut count = vec![0u32; n + 1];
        for &[i, j] in &pairs {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let offset = count.clone();
        let mut fill = count;
        let mut neighbour = vec![0u32; 2 * pairs.len()];
        let mut link = vec![0u32; 2 * pairs.len()];
        for (k, &[i, j]) in pairs.iter().enumerate() {
            for (a, b) in [(i, j), (j, i)] {
                let slot = fill[a as usize] as usize;
                neighbour[slot] = b;
                link[slot] = k as u32;
                fill[a as usize] += 1;
            }
        }
        let state = vec![LinkState::Intact; pairs.len()];
        let (failure_mode, failure_time) = (vec![0; pairs.len()], vec![f64::NAN; pairs.len()]);
        Links { pairs, length, section, state, failure_mode, failure_time, offset, neighbour, link }
    }

    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Mark a link broken; returns false if it already was.
    pub fn break_link(&mut self, k: usize, mode: FailureMode, time: f64) -> bool {
        if self.state[k] == LinkState::Broken {
            return false;
        }
        self.state[k] = LinkState::Broken;
        self.failure_mode[k] = mode as u8;
        self.failure_time[k] = time;
        true
    }

    pub fn broken_count(&self) -> usize {
        self.state.iter().filter(|s| **s == LinkState::Broken).count()
    }

    pub fn neighbours(&self, i: usize) -> &[u32] {
        &self.neighbour[self.offset[i] as usize..self.offset[i + 1] as usize]
    }

    /// Mean number of links per element.
    pub fn mean_coordination(&self, n_elements: usize) -> f64 {
        if n_elements == 0 {
            0.0
        } else {
            2.0 * self.pairs.len() as f64 / n_elements as f64
        }
    }
}

/// Everything that describes the physical system (no law state, no integrator state).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Model {
    /// Out-of-plane depth l (m); 1 by default.
    pub depth: f64,
    pub plane: Plane,
    pub materials: Vec<Material>,
    pub elements: Elements,
    pub groups: Groups,
    pub walls: Vec<Wall>,
    pub links: Links,
}

impl Model {
    pub fn new(materials: Vec<Material>) -> Model {
        Model {
            depth: 1.0,
            plane: Plane::Strain,
            materials,
            elements: Elements::default(),
            groups: Groups::default(),
            walls: Vec::new(),
            links: Links::default(),
        }
    }

    pub fn material_of(&self, i: usize) -> &Material {
        &self.materials[self.elements.material[i] as usize]
    }

    /// Two walls that overlap along a line would make a disc touching both feel the contact twice.
    pub fn check_walls(&self) -> Result<()> {
        for (j, b) in self.walls.iter().enumerate() {
            if b.length() == 0.0 {
                return Err(Error::input(format!("wall[{}]", b.name), "zero length", "a wall needs two distinct end points"));
            }
            for a in &self.walls[..j] {
                let shared = a.collinear_overlap(b);
                if shared > 0.0 {
                    return Err(Error::input(
                        format!("wall[{}]", b.name),
                        format!("{:?}–{:?}", b.a, b.b),
                        format!("overlaps wall[{}] along {shared:.4} m; overlapping walls double the contact force", a.name),
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_csr_lists_each_pair_from_both_ends() {
        let mut e = Elements::default();
        for k in 0..3 {
            e.push([2.0 * k as f64, 0.0], 1.0, 1.0, 0, 0, 1.0, 1.0);
        }
        let links = Links::build(&e, 0.01);
        assert_eq!(links.pairs, vec![[0, 1], [1, 2]]);
        assert_eq!(links.neighbours(1), &[0, 2]);
        assert_eq!(links.neighbours(0), &[1]);
        assert_eq!(links.length, vec![2.0, 2.0]);
        assert!((links.section[0] - 2.0 / 3f64.sqrt()).abs() < 1e-15);
        assert!((links.mean_coordination(3) - 4.0 / 3.0).abs() < 1e-15);
    }
}
