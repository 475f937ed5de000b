//! Interaction laws. Each law is one module behind the [`Interaction`] trait: it adds forces and
//! moments for the current state, reports its energy, and gives the action of its linearised
//! stiffness (for the critical time step). The integrator never knows which laws it runs.

pub mod elastic_wave;
pub mod embedded_bars;
pub mod interface;
pub mod element_springs;
pub mod pore_springs;
pub mod reinforcement;

use crate::geom::Vec2;
use crate::model::{FailureMode, Model};

/// A value per degree of freedom: forces and moments, or displacements and rotations.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Dofs {
    pub translation: Vec<Vec2>,
    pub rotation: Vec<f64>,
}

impl Dofs {
    pub fn zeros(n: usize) -> Dofs {
        Dofs { translation: vec![[0.0; 2]; n], rotation: vec![0.0; n] }
    }

    pub fn fill_zero(&mut self) {
        self.translation.fill([0.0; 2]);
        self.rotation.fill(0.0);
    }

    pub fn dot(&self, other: &Dofs) -> f64 {
        let t: f64 = self.translation.iter().zip(&other.translation).map(|(a, b)| a[0] * b[0] + a[1] * b[1]).sum();
        let r: f64 = self.rotation.iter().zip(&other.rotation).map(|(a, b)| a * b).sum();
        t + r
    }

    /// self += a x
    pub fn axpy(&mut self, a: f64, x: &Dofs) {
        for (p, q) in self.translation.iter_mut().zip(&x.translation) {
            p[0] += a * q[0];
            p[1] += a * q[1];
        }
        for (p, q) in self.rotation.iter_mut().zip(&x.rotation) {
            *p += a * q;
        }
    }

    pub fn scale(&mut self, a: f64) {
        self.translation.iter_mut().for_each(|p| *p = [a * p[0], a * p[1]]);
        self.rotation.iter_mut().for_each(|p| *p *= a);
    }
}

/// Energy terms a law keeps (J per model depth).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LawEnergy {
    /// Stored in springs now.
    pub elastic: f64,
    /// Work done on the elements by moving walls, since the start.
    pub wall_work: f64,
    /// Spent opening softening cracks since the start (part of the work not stored; the
    /// elastic-wave law books it, the pore-spring law leaves its softening in the remainder).
    pub fracture: f64,
    /// Spent in plastic flow and damage since the start (bar steel and bond, concrete crushing).
    pub plastic: f64,
}

/// Line cells for output: contacts and links between elements.
#[derive(Clone, Debug, Default)]
pub struct LineSet {
    pub lines: Vec<[u32; 2]>,
    /// 0 = link, 1 = contact, 2 = reinforcing bar.
    pub kind: Vec<i32>,
    /// Normal force (N per model depth), compression positive.
    pub normal_force: Vec<f64>,
    /// Link state (`LinkState` as a number) for links, −1 for contacts.
    pub state: Vec<i32>,
}

pub trait Interaction: Send {
    fn name(&self) -> &'static str;
    /// Add this law's forces and moments at the current state; `dt` is the step just taken.
    fn add_forces(&mut self, model: &Model, dt: f64, out: &mut Dofs);
    fn energy(&self) -> LawEnergy;
    /// y += K v with K the stiffness linearised about the current state.
    fn add_stiffness_product(&self, model: &Model, v: &Dofs, y: &mut Dofs);
    /// y += K v for stiffness-proportional damping: like `add_stiffness_product`, but only for
    /// interactions that are active now (a contact law must leave out pairs not in contact).
    fn add_damping_product(&self, model: &Model, v: &Dofs, y: &mut Dofs) {
        self.add_stiffness_product(model, v, y);
    }
    /// The stiffest spring a single pair can have (N/m): bounds the time step before any contact exists.
    fn max_pair_stiffness(&self, model: &Model) -> f64;
    /// max 2k/m over the pairs this law joins (rad²/s²): the pair bound of the time step. By
    /// default the stiffest pair on the lightest element that is not a bar node (bar nodes are
    /// light, and only the bar law joins them).
    fn pair_frequency_squared(&self, model: &Model) -> f64 {
        let e = &model.elements;
        let lightest = (0..e.len()).filter(|&i| !e.bar_node[i]).map(|i| e.mass[i]).fold(f64::INFINITY, f64::min);
        2.0 * self.max_pair_stiffness(model) / lightest
    }
    /// Append the lines this law draws (contacts, links).
    fn lines(&self, out: &mut LineSet);
    /// Called when walls are switched on or off.
    fn walls_changed(&mut self) {}
    /// Links this law finds failed at the current state; the simulation marks them broken in
    /// `model.links` and then calls [`Interaction::links_changed`] on every law.
    fn failed_links(&mut self, _model: &Model, _out: &mut Vec<LinkFailure>) {}
    /// Called after some links changed state (e.g. to rebuild a continuum operator).
    fn links_changed(&mut self, _model: &Model) {}
    /// Per-element fields this law computes (e.g. strain, stress), for output.
    fn element_fields(&self, _out: &mut Vec<(String, Vec<f64>)>) {}
    /// The embedded bars, if this law is theirs (bar forces, slips and states for output).
    fn embedded_bars(&self) -> Option<&embedded_bars::EmbeddedBars> {
        None
    }
    /// The whole law as a checkpoint stores it (`crate::checkpoint`).
    fn saved(&self) -> SavedLawRef<'_>;
}

/// A law in a checkpoint: one variant per law type, holding all of its state. The variants'
/// order is part of the checkpoint format: add new laws at the end.
#[derive(serde::Serialize)]
pub enum SavedLawRef<'a> {
    ElementSprings(&'a element_springs::ElementSprings),
    ElasticWave(&'a elastic_wave::ElasticWave),
    EmbeddedBars(&'a embedded_bars::EmbeddedBars),
    PoreSprings(&'a pore_springs::PoreSprings),
    Reinforcement(&'a reinforcement::Reinforcement),
}

/// A law read back from a checkpoint ([`SavedLawRef`]'s variants, owned).
#[derive(serde::Deserialize)]
pub enum SavedLaw {
    ElementSprings(element_springs::ElementSprings),
    ElasticWave(elastic_wave::ElasticWave),
    EmbeddedBars(embedded_bars::EmbeddedBars),
    PoreSprings(pore_springs::PoreSprings),
    Reinforcement(reinforcement::Reinforcement),
}

impl SavedLaw {
    pub fn into_law(self) -> Box<dyn Interaction> {
        match self {
            SavedLaw::ElementSprings(l) => Box::new(l),
            SavedLaw::ElasticWave(l) => Box::new(l),
            SavedLaw::EmbeddedBars(l) => Box::new(l),
            SavedLaw::PoreSprings(l) => Box::new(l),
            SavedLaw::Reinforcement(l) => Box::new(l),
        }
    }
}

/// serde of a simulation's laws, through [`Interaction::saved`] and [`SavedLaw`].
pub mod saved {
    use super::{Interaction, SavedLaw};
    use serde::{Deserialize, Deserializer, Serializer};

    #[allow(clippy::borrowed_box)]
    pub fn serialize<S: Serializer>(laws: &[Box<dyn Interaction>], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(laws.iter().map(|l| l.saved()))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Box<dyn Interaction>>, D::Error> {
        Ok(Vec::<SavedLaw>::deserialize(d)?.into_iter().map(SavedLaw::into_law).collect())
    }
}

/// How links break.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Breakage {
    /// Links never break.
    None,
    /// A link breaks the moment a criterion is exceeded.
    Brittle,
    /// Linear tension softening dissipating `fracture_energy` G_f (J/m²) per unit crack face.
    Softening { fracture_energy: f64 },
}

/// A link that failed, and how.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinkFailure {
    pub link: usize,
    pub mode: FailureMode,
}
