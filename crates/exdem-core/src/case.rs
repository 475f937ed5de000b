//! Case files: a TOML (or JSON, from the Python API) document that fully describes a run —
//! materials, regions (packings), walls, groups, laws, boundary conditions, time step, stages,
//! sensors and outputs. Parsing is strict: unknown keys and bad values are errors that name the
//! field, the value and the rule. The field-by-field reference is docs/case-format.md.

use serde::Deserialize;

use crate::boundary::{AbsorbingBoundary, BoundaryCondition, Load, Prescription, TimeFunction};
use crate::error::{Error, Result};
use crate::free_field::FreeFieldBoundary;
use crate::geom::{add, dot, norm, perp, scale, sub, Wall};
use crate::laws::elastic_wave::{ElasticWave, ElasticWaveParams, FailureCriterion, ForceForm, Gradient, PaperModulus};
use crate::laws::element_springs::{ElementSpringParams, ElementSprings};
use crate::laws::pore_springs::{calibrate, ElasticConstants, PoreSpringParams, PoreSprings};
use crate::laws::embedded_bars::{self, Bar, BondLaw, EmbeddedBars};
use crate::laws::interface::{interface, InterfaceParams};
use crate::laws::Breakage;
use crate::laws::reinforcement::{BarSteel, Reinforcement};
use crate::laws::Interaction;
use crate::material::{Crushing, Material, Plane};
use crate::members::{Layout, Member};
use crate::model::{dof, Links, Model};
use crate::packing::{self, Disc, Lattice, Polygon, RadiusDistribution, RandomSpec};
use crate::simulation::{CriticalStep, Damping, Simulation};

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    #[serde(default)]
    pub title: String,
    #[serde(default)]
    pub model: ModelSpec,
    pub material: Vec<MaterialSpec>,
    #[serde(default)]
    pub region: Vec<RegionSpec>,
    #[serde(default)]
    pub member: Vec<MemberSpec>,
    #[serde(default)]
    pub bars: Vec<BarsSpec>,
    #[serde(default)]
    pub wall: Vec<WallSpec>,
    #[serde(default)]
    pub group: Vec<GroupSpec>,
    #[serde(default)]
    pub laws: LawsSpec,
    pub links: Option<LinksSpec>,
    #[serde(default)]
    pub bc: Vec<BcSpec>,
    #[serde(default)]
    pub load: Vec<LoadSpec>,
    #[serde(default)]
    pub absorbing: Vec<AbsorbingSpec>,
    #[serde(default)]
    pub tie: Vec<TieSpec>,
    #[serde(default)]
    pub free_field: Vec<FreeFieldSpec>,
    #[serde(default)]
    pub time: TimeSpec,
    pub stage: Vec<StageSpec>,
    #[serde(default)]
    pub sensor: Vec<SensorSpec>,
    #[serde(default)]
    pub output: OutputSpec,
    /// The ground motions the Python side resolved into tables (record, scale, PGA, …), copied
    /// into summary.json as they are.
    #[serde(default)]
    pub motions: Vec<serde_json::Value>,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PlaneSpec {
    Strain,
    Stress,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AreaSpec {
    /// Cell of the power diagram clipped to the region: total mass = ρ × region area.
    Cell,
    /// π r² (the paper's literal choice).
    Disc,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    #[serde(default = "plane_strain")]
    pub plane: PlaneSpec,
    #[serde(default = "one")]
    pub depth: f64,
    #[serde(default = "earth_gravity")]
    pub gravity: [f64; 2],
    #[serde(default = "cell_area")]
    pub tributary_area: AreaSpec,
    /// Build a model above the size limits (`MAX_ELEMENTS`, `MAX_GRID_CELLS`).
    #[serde(default)]
    pub allow_large: bool,
}

impl Default for ModelSpec {
    fn default() -> Self {
        ModelSpec { plane: PlaneSpec::Strain, depth: 1.0, gravity: earth_gravity(), tributary_area: AreaSpec::Cell, allow_large: false }
    }
}

fn plane_strain() -> PlaneSpec {
    PlaneSpec::Strain
}
fn one() -> f64 {
    1.0
}
fn earth_gravity() -> [f64; 2] {
    [0.0, -9.81]
}
fn cell_area() -> AreaSpec {
    AreaSpec::Cell
}
fn yes() -> bool {
    true
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    pub name: String,
    #[serde(rename = "E")]
    pub e: f64,
    pub nu: f64,
    pub rho: f64,
    #[serde(default)]
    pub friction_angle: f64,
    #[serde(default)]
    pub cohesion: f64,
    #[serde(default)]
    pub tensile_strength: f64,
    #[serde(default)]
    pub damping_ratio: f64,
    /// f_c (Pa): crushing in compression with the elastic-wave law (see `material::Crushing`).
    pub compressive_strength: Option<f64>,
    #[serde(default = "peak_strain")]
    pub peak_strain: f64,
    /// G_c (J/m²); default 8.8 √f_c N/mm (Nakamura & Higai 2001).
    pub crushing_energy: Option<f64>,
    #[serde(default = "residual_strength")]
    pub residual_strength: f64,
}

fn peak_strain() -> f64 {
    2e-3
}
fn residual_strength() -> f64 {
    0.1
}

/// G_c = 8.8 √f_c N/mm (f_c in MPa), Nakamura & Higai's fit to compression tests, in J/m².
pub fn default_crushing_energy(strength: f64) -> f64 {
    8.8e3 * (strength / 1e6).sqrt()
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PackingKind {
    Hexagonal,
    Square,
    Random,
    Explicit,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DistributionSpec {
    Uniform,
    UniformArea,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    pub name: String,
    pub material: String,
    pub packing: PackingKind,
    /// [x0, z0, x1, z1]
    pub rectangle: Option<[f64; 4]>,
    pub polygon: Option<Vec<[f64; 2]>>,
    /// Polygons cut out of the rectangle or polygon (tunnels, culverts, openings).
    #[serde(default)]
    pub holes: Vec<Vec<[f64; 2]>>,
    pub radius: Option<f64>,
    pub rmin: Option<f64>,
    pub rmax: Option<f64>,
    pub distribution: Option<DistributionSpec>,
    pub porosity: Option<f64>,
    #[serde(default)]
    pub seed: u64,
    #[serde(default = "overlap_tolerance")]
    pub overlap_tolerance: f64,
    pub x: Option<Vec<f64>>,
    pub z: Option<Vec<f64>>,
    pub r: Option<Vec<f64>>,
}

fn overlap_tolerance() -> f64 {
    1e-3
}

/// A structural member: a multi-row strip of elements along a centreline polyline (members.rs).
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct MemberSpec {
    pub name: String,
    pub material: String,
    /// Centreline [[x, z], ...], at least two points.
    pub points: Vec<[f64; 2]>,
    /// Section depth (m).
    pub depth: f64,
    /// Element rows across the depth (≥ 2).
    pub rows: usize,
    /// Area (m², in the model depth) of the reinforcing bars along each face; needs [laws.reinforcement].
    pub bar_area: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    pub name: String,
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub material: String,
    #[serde(default)]
    pub velocity: [f64; 2],
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct GroupSpec {
    pub name: String,
    /// Only elements of this region.
    pub region: Option<String>,
    /// Only elements whose centre lies in [x0, z0, x1, z1].
    #[serde(rename = "box")]
    pub bbox: Option<[f64; 4]>,
    /// The one element nearest to this point (among the others' selection).
    pub nearest: Option<[f64; 2]>,
    /// Explicit element indices.
    pub elements: Option<Vec<u32>>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct LawsSpec {
    pub element_springs: Option<ElementSpringsSpec>,
    pub elastic_wave: Option<ElasticWaveSpec>,
    pub pore_springs: Option<PoreSpringsSpec>,
    pub reinforcement: Option<ReinforcementSpec>,
    pub bars: Option<BarsLawSpec>,
    pub interface: Option<InterfaceSpec>,
}

impl Default for LawsSpec {
    fn default() -> Self {
        LawsSpec { element_springs: Some(ElementSpringsSpec::default()), elastic_wave: None, pore_springs: None, reinforcement: None, bars: None, interface: None }
    }
}

/// `[laws.interface]`: structure bonded to soil until its links fail (docs/case-format.md).
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct InterfaceSpec {
    /// Pairs of regions or members whose links the interface carries.
    pub between: Vec<[String; 2]>,
    /// α of k_n = α M w l / d (M, d of the softer material).
    #[serde(default = "interface_stiffness")]
    pub stiffness: f64,
    /// Strengths; absent: the softer material's.
    pub tensile_strength: Option<f64>,
    pub cohesion: Option<f64>,
    pub friction_angle: Option<f64>,
    #[serde(default = "brittle")]
    pub breakage: BreakageSpec,
    pub fracture_energy: Option<f64>,
}

fn interface_stiffness() -> f64 {
    crate::laws::interface::DEFAULT_INTERFACE_STIFFNESS
}

/// `[laws.elastic_wave]`: the Suzuki–Hakuno continuum law on the links (docs/case-format.md, `[laws.elastic_wave]`).
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ElasticWaveSpec {
    #[serde(default = "yes")]
    pub enabled: bool,
    #[serde(default = "cell_gradient")]
    pub gradient: Gradient,
    #[serde(default = "conservative")]
    pub force: ForceForm,
    #[serde(default = "p_wave")]
    pub modulus: PaperModulus,
    #[serde(default = "hourglass")]
    pub hourglass: f64,
    #[serde(default = "yes")]
    pub corotational: bool,
    /// "none" (default), "brittle" or "softening" (tension, with `fracture_energy`).
    #[serde(default = "no_breakage")]
    pub breakage: BreakageSpec,
    /// G_f (J/m²), with breakage = "softening".
    pub fracture_energy: Option<f64>,
    /// G_II (J/m²), with breakage = "softening": shear failures soften too (absent: brittle).
    pub shear_fracture_energy: Option<f64>,
    /// What links fail on: "principal" (default), "stress" or "strain".
    #[serde(default)]
    pub criterion: CriterionSpec,
    /// Regions whose elements form the continuum (default: all); links to other elements are
    /// left to the other laws.
    pub regions: Option<Vec<String>>,
    /// μ_c / μ of the tie between each disc's rotation and the continuum's (0: free discs).
    #[serde(default = "rotation_tie")]
    pub rotation_tie: f64,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum CriterionSpec {
    #[default]
    Principal,
    Stress,
    Strain,
}

fn cell_gradient() -> Gradient {
    Gradient::Cell
}
fn conservative() -> ForceForm {
    ForceForm::Conservative
}
fn p_wave() -> PaperModulus {
    PaperModulus::PWave
}
fn hourglass() -> f64 {
    crate::laws::elastic_wave::DEFAULT_HOURGLASS
}
fn rotation_tie() -> f64 {
    crate::laws::elastic_wave::DEFAULT_ROTATION_TIE
}

/// Steel of the reinforcing bars of `[[member]]`s with `bar_area`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ReinforcementSpec {
    #[serde(rename = "E", default = "steel_modulus")]
    pub e: f64,
    pub yield_stress: f64,
    #[serde(default = "steel_hardening")]
    pub hardening: f64,
    pub rupture_strain: f64,
}

/// Embedded reinforcement of one member (laws/embedded_bars.rs): longitudinal bars on both faces
/// at `cover` from them, and transverse bars (stirrup legs) across the section every `spacing`,
/// inside the concrete of `region`. Groups `<name>.start` and `<name>.end` hold the longitudinal
/// bars' end nodes (fix `.start` to anchor the bars in a foundation), `<name>` all its nodes.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct BarsSpec {
    pub name: String,
    pub region: String,
    /// The member's centreline [[x, z], ...].
    pub axis: Vec<[f64; 2]>,
    /// Section depth across the axis (m).
    pub depth: f64,
    /// From each face to the centre of its longitudinal bars (m).
    pub cover: f64,
    pub longitudinal: Option<BarSizeSpec>,
    pub transverse: Option<StirrupSpec>,
    /// Node spacing along the bars (m); default the host region's element diameter.
    pub node_spacing: Option<f64>,
}

#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct BarSizeSpec {
    /// Steel area of one face's bars in the model depth (m²).
    pub area: f64,
    pub diameter: f64,
}

#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct StirrupSpec {
    /// Steel area of one layer of legs in the model depth (m²).
    pub area: f64,
    pub diameter: f64,
    pub spacing: f64,
}

/// Steel and bond of the `[[bars]]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct BarsLawSpec {
    #[serde(rename = "E", default = "steel_modulus")]
    pub e: f64,
    pub yield_stress: f64,
    #[serde(default = "steel_hardening")]
    pub hardening: f64,
    pub rupture_strain: f64,
    /// Base of the rupture strain (m); default 0.2 m, the gauge of a bar tensile test.
    #[serde(default = "gauge_length")]
    pub gauge_length: f64,
    #[serde(default = "steel_density")]
    pub density: f64,
    #[serde(default)]
    pub bond: BondSpec,
}

/// The bond–slip envelope; unset values follow fib Model Code 2010 (pull-out, good bond) from
/// the host concrete's compressive strength.
#[derive(Deserialize, Debug, Clone, Copy, Default)]
#[serde(deny_unknown_fields)]
pub struct BondSpec {
    pub tau_max: Option<f64>,
    pub s1: Option<f64>,
    pub s2: Option<f64>,
    pub s3: Option<f64>,
    pub alpha: Option<f64>,
    pub tau_f: Option<f64>,
}

fn gauge_length() -> f64 {
    0.2
}
fn steel_density() -> f64 {
    7850.0
}

fn steel_modulus() -> f64 {
    2e11
}
fn steel_hardening() -> f64 {
    0.01
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BreakageSpec {
    None,
    Brittle,
    Softening,
}

/// Pore springs (Meguro–Hakuno); see docs/case-format.md, `[laws.pore_springs]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct PoreSpringsSpec {
    #[serde(default = "yes")]
    pub enabled: bool,
    /// k_n = c1 E l; give c1 and c2 together. Default: calibrated per material so that a regular
    /// hexagonal assembly has the material's E and ν in the model's plane.
    pub c1: Option<f64>,
    /// k_t = c2 G l.
    pub c2: Option<f64>,
    #[serde(default = "brittle")]
    pub breakage: BreakageSpec,
    /// G_f (J/m²), with breakage = "softening".
    pub fracture_energy: Option<f64>,
    /// Regions or members whose links carry pore springs (default: all); links to other
    /// elements are left to the other laws.
    pub regions: Option<Vec<String>>,
}

fn brittle() -> BreakageSpec {
    BreakageSpec::Brittle
}
fn no_breakage() -> BreakageSpec {
    BreakageSpec::None
}

/// The materials of the elements linked within `regions` (None: everywhere).
fn linked_materials(model: &Model, regions: &Option<Vec<u32>>) -> std::collections::BTreeSet<u32> {
    let e = &model.elements;
    let inside = |i: u32| regions.as_ref().is_none_or(|r| r.contains(&e.region[i as usize]));
    model.links.pairs.iter().filter(|p| p.iter().all(|&i| inside(i))).flat_map(|p| p.map(|i| e.material[i as usize])).collect()
}

/// Materials whose links can break need strengths.
fn need_strengths(model: &Model, materials: &std::collections::BTreeSet<u32>, at: &str, law: &str) -> Result<()> {
    for &k in materials {
        let m = &model.materials[k as usize];
        for (key, value) in [("tensile_strength", m.tensile_strength), ("cohesion", m.cohesion)] {
            if !(value > 0.0) {
                return Err(Error::input(
                    format!("material[{}].{key}", m.name),
                    value,
                    format!("elements linked by breakable {law} need a {key} > 0; give one or set {at}.breakage = \"none\""),
                ));
            }
        }
    }
    Ok(())
}

/// The breakage of a law from its `breakage` and `fracture_energy` keys under `at`.
fn breakage(at: &str, spec: BreakageSpec, fracture_energy: Option<f64>) -> Result<Breakage> {
    Ok(match (spec, fracture_energy) {
        (BreakageSpec::None, None) => Breakage::None,
        (BreakageSpec::Brittle, None) => Breakage::Brittle,
        (BreakageSpec::Softening, Some(g)) => Breakage::Softening { fracture_energy: positive(format!("{at}.fracture_energy"), g)? },
        (BreakageSpec::Softening, None) => return Err(Error::input(format!("{at}.fracture_energy"), "(missing)", "breakage = \"softening\" needs the fracture energy G_f (J/m²)")),
        (_, Some(g)) => return Err(Error::input(format!("{at}.fracture_energy"), g, "only used with breakage = \"softening\"")),
    })
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ElementSpringsSpec {
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Normal stiffness (N/m per model depth); default E* l.
    pub kn: Option<f64>,
    #[serde(default = "shear_ratio")]
    pub shear_ratio: f64,
    /// Verlet skin (m); default half the smallest radius.
    pub skin: Option<f64>,
    /// Whether pairs joined by an intact link also feel contact: `include` (in parallel, the
    /// pore-spring model) or `skip` (the link's continuum law carries them until it breaks).
    #[serde(default = "skip_linked")]
    pub linked_pairs: LinkedPairs,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LinkedPairs {
    Include,
    Skip,
}

/// Linked pairs are left to their link by default: the calibration of the continuum laws (c1,
/// c2 of the pore springs) does not account for element springs in parallel, which stiffen a
/// member in compression only (DESIGN §3.2).
fn skip_linked() -> LinkedPairs {
    LinkedPairs::Skip
}

impl Default for ElementSpringsSpec {
    fn default() -> Self {
        ElementSpringsSpec { enabled: true, kn: None, shear_ratio: shear_ratio(), skin: None, linked_pairs: LinkedPairs::Skip }
    }
}

fn shear_ratio() -> f64 {
    0.25
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct LinksSpec {
    /// Link pairs whose gap is ≤ gap_tolerance · (r_i + r_j) at set-up.
    #[serde(default = "gap_tolerance")]
    pub gap_tolerance: f64,
    /// Which pairs to link: by the gap tolerance, or every pair whose power cells share a face
    /// (the continuum's neighbours, whatever the gaps of a random packing).
    #[serde(default)]
    pub rule: LinkRule,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum LinkRule {
    #[default]
    Gap,
    Power,
}

fn gap_tolerance() -> f64 {
    0.05
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BcKind {
    Fixed,
    Velocity,
    Acceleration,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct SineSpec {
    pub amplitude: f64,
    pub frequency: f64,
    #[serde(default)]
    pub phase: f64,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    pub time: Vec<f64>,
    pub value: Vec<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct BcSpec {
    pub group: String,
    pub kind: BcKind,
    #[serde(default = "all_dofs")]
    pub dofs: Vec<String>,
    pub value: Option<f64>,
    pub sine: Option<SineSpec>,
    pub table: Option<TableSpec>,
}

/// A force on a group (`boundary::Load`): `force` times a multiplier in time (`value`, `sine` or
/// `table`; default 1).
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct LoadSpec {
    pub group: String,
    pub force: [f64; 2],
    pub value: Option<f64>,
    pub sine: Option<SineSpec>,
    pub table: Option<TableSpec>,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum InputKind {
    /// The velocity given is the free-surface (outcrop) motion, twice the incident wave.
    Outcrop,
    /// The velocity given is the upgoing incident wave.
    Incident,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct AbsorbingSpec {
    pub group: String,
    /// Outward normal of the edge: "-z" (base), "+x", "-x" (sides).
    pub normal: String,
    /// Free-field velocity driving the boundary along x, as a table (m/s).
    pub input_x: Option<TableSpec>,
    pub input_z: Option<TableSpec>,
    #[serde(default = "outcrop")]
    pub input_kind: InputKind,
    /// The material of the half-space beyond the edge; default: each edge element's own.
    pub material: Option<String>,
}

fn outcrop() -> InputKind {
    InputKind::Outcrop
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct TieSpec {
    /// Two groups of equal size, paired by their reference height z.
    pub a: String,
    pub b: String,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct FreeFieldSpec {
    /// The elements of a lateral side, coupled to a free-field column built from them.
    pub group: String,
    /// Outward normal of the side: "-x" (left) or "+x" (right).
    pub normal: String,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RayleighSpec {
    pub ratio: f64,
    /// The two frequencies (Hz) at which the damping ratio is `ratio`.
    pub frequencies: [f64; 2],
}

fn all_dofs() -> Vec<String> {
    vec!["x".into(), "z".into(), "rot".into()]
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Fixed step (s); must not exceed the critical step.
    pub dt: Option<f64>,
    /// dt = safety × critical step when `dt` is not given.
    #[serde(default = "safety")]
    pub safety: f64,
}

impl Default for TimeSpec {
    fn default() -> Self {
        TimeSpec { dt: None, safety: safety() }
    }
}

fn safety() -> f64 {
    0.5
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    pub name: String,
    /// Length of the stage (s); or give `steps`.
    pub duration: Option<f64>,
    pub steps: Option<u64>,
    #[serde(default)]
    pub mass_damping: f64,
    #[serde(default)]
    pub local_damping: f64,
    /// Rayleigh damping C = αM + βK (replaces `mass_damping`).
    pub rayleigh: Option<RayleighSpec>,
    #[serde(default = "yes")]
    pub gravity: bool,
    /// Names of the walls present in this stage; default all.
    pub walls: Option<Vec<String>>,
    /// End the stage early once the unbalanced-force ratio falls below this value.
    pub until_unbalanced: Option<f64>,
    /// Seconds over which gravity grows linearly from zero to full at the stage's start.
    pub gravity_ramp: Option<f64>,
    /// `false` holds off link breaking during the stage (a gravity set-up that must not crack).
    #[serde(default = "yes")]
    pub breakage: bool,
    /// Damping of named regions, members or groups, replacing the stage's own on their elements.
    #[serde(default)]
    pub region_damping: Vec<RegionDampingSpec>,
    /// A group whose mean velocity the mass-proportional damping is relative to (a rigid base).
    pub damping_relative_to: Option<String>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RegionDampingSpec {
    /// Region, member or group names.
    pub regions: Vec<String>,
    pub mass_damping: Option<f64>,
    pub rayleigh: Option<RayleighSpec>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    pub name: String,
    pub group: Option<String>,
    pub point: Option<[f64; 2]>,
    /// Another sensor below this one: `exdem post` writes the storey drift ratio
    /// (u_x − u_x,below) / (z − z_below) between them.
    pub drift_below: Option<String>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    #[serde(default = "yes")]
    pub vtk: bool,
    /// Seconds between VTK frames; default: 50 frames over the run.
    pub frame_interval: Option<f64>,
    /// Seconds between history rows (sensors, energy); default: 2000 rows over the run.
    pub history_interval: Option<f64>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec { vtk: true, frame_interval: None, history_interval: None }
    }
}

/// Keys that each table accepts, for suggestions when a key is misspelt.
fn closest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let distance = |a: &str, b: &str| {
        let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for i in 1..=a.len() {
            let mut prev = row[0];
            row[0] = i;
            for j in 1..=b.len() {
                let cur = row[j];
                row[j] = (row[j] + 1).min(row[j - 1] + 1).min(prev + usize::from(a[i - 1] != b[j - 1]));
                prev = cur;
            }
        }
        row[b.len()]
    };
    candidates
        .iter()
        .map(|c| (distance(&word.to_lowercase(), &c.to_lowercase()), *c))
        .filter(|(d, c)| *d <= 2.max(c.len() / 3))
        .min()
        .map(|(_, c)| c)
}

/// Turn serde's messages into one line: field path, what was wrong, and a suggestion.
fn explain(path: String, message: &str, line: Option<usize>) -> Error {
    let at = line.map(|l| format!(" (line {l})")).unwrap_or_default();
    let first = message.lines().next().unwrap_or(message).trim().to_string();
    if let Some(rest) = first.strip_prefix("unknown field `") {
        let (key, tail) = rest.split_once('`').unwrap_or((rest, ""));
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        let hint = closest(key, &expected).map(|s| format!("; did you mean `{s}`?")).unwrap_or_else(|| format!("; accepted keys: {}", expected.join(", ")));
        let field = if path.is_empty() || path == "." {
            key.to_string()
        } else if path == key || path.ends_with(&format!(".{key}")) {
            path
        } else {
            format!("{path}.{key}")
        };
        return Error::input(format!("{field}{at}"), key, format!("unknown key{hint}"));
    }
    if let Some(rest) = first.strip_prefix("missing field `") {
        let key = rest.split('`').next().unwrap_or(rest);
        let field = if path.is_empty() || path == "." { key.to_string() } else { format!("{path}.{key}") };
        return Error::input(format!("{field}{at}"), "(missing)", "this field is required");
    }
    if let Some(rest) = first.strip_prefix("unknown variant `") {
        let (word, tail) = rest.split_once('`').unwrap_or((rest, ""));
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        let hint = closest(word, &expected).map(|s| format!("did you mean `{s}`? ")).unwrap_or_default();
        return Error::input(format!("{path}{at}"), word, format!("{hint}allowed: {}", expected.join(", ")));
    }
    let field = if path.is_empty() || path == "." { "case".to_string() } else { path };
    for prefix in ["invalid type: ", "invalid value: ", "invalid length "] {
        if let Some(rest) = first.strip_prefix(prefix) {
            if let Some((found, expected)) = rest.rsplit_once(", expected ") {
                return Error::input(format!("{field}{at}"), found, format!("expected {expected}"));
            }
        }
    }
    Error::input(format!("{field}{at}"), "invalid", first)
}

impl CaseFile {
    pub fn from_toml(text: &str) -> Result<CaseFile> {
        let line_of = |span: Option<std::ops::Range<usize>>| span.map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        let de = toml::de::Deserializer::parse(text).map_err(|e| Error::input(format!("case (line {})", line_of(e.span()).unwrap_or(0)), "TOML syntax", e.message().to_string()))?;
        serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            explain(path, inner.message(), line_of(inner.span()))
        })
    }

    pub fn from_json(text: &str) -> Result<CaseFile> {
        let mut de = serde_json::Deserializer::from_str(text);
        serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            explain(path, &e.into_inner().to_string(), None)
        })
    }
}

/// A stage ready to run.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Stage {
    pub name: String,
    pub steps: u64,
    pub damping: Damping,
    pub gravity: bool,
    pub walls: Option<Vec<String>>,
    pub until_unbalanced: Option<f64>,
    pub gravity_ramp: Option<f64>,
    pub breakage: bool,
    /// Per-element damping (from `region_damping` or `damping_relative_to`), replacing α and β.
    pub damping_field: Option<crate::simulation::DampingField>,
}

/// A sensor: a weighted mean of some elements' motion and fields.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Sensor {
    pub name: String,
    pub elements: Vec<u32>,
    /// Weights summing to 1.
    pub weights: Vec<f64>,
    /// The weighted reference position.
    pub reference: [f64; 2],
    pub drift_below: Option<String>,
}

/// Inverse-distance weights (1/d²) of the three elements nearest to `p` at their reference
/// positions; an element at the point itself takes all the weight.
/// Lower and upper corners of the elements' discs at set-up, grown by the largest radius.
fn model_extent(e: &crate::model::Elements) -> [[f64; 2]; 2] {
    let grow = e.radius.iter().fold(0.0, |a: f64, &r| a.max(r));
    e.reference.iter().zip(&e.radius).fold([[f64::INFINITY; 2], [f64::NEG_INFINITY; 2]], |[lo, hi], (x, &r)| {
        [[lo[0].min(x[0] - r - grow), lo[1].min(x[1] - r - grow)], [hi[0].max(x[0] + r + grow), hi[1].max(x[1] + r + grow)]]
    })
}

fn point_weights(e: &crate::model::Elements, p: [f64; 2]) -> (Vec<u32>, Vec<f64>) {
    let d2 = |i: usize| (e.reference[i][0] - p[0]).powi(2) + (e.reference[i][1] - p[1]).powi(2);
    let mut order: Vec<u32> = (0..e.len() as u32).collect();
    let k = order.len().min(3);
    order.select_nth_unstable_by(k - 1, |&a, &b| d2(a as usize).total_cmp(&d2(b as usize)));
    let mut near: Vec<u32> = order[..k].to_vec();
    near.sort_by(|&a, &b| d2(a as usize).total_cmp(&d2(b as usize)));
    let closest = d2(near[0] as usize);
    if closest <= 1e-12 * e.radius[near[0] as usize].powi(2) {
        return (vec![near[0]], vec![1.0]);
    }
    let w: Vec<f64> = near.iter().map(|&i| 1.0 / d2(i as usize)).collect();
    let total: f64 = w.iter().sum();
    (near, w.into_iter().map(|x| x / total).collect())
}

/// Everything a run needs, built and checked from a case file.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Prepared {
    pub title: String,
    pub sim: Simulation,
    pub stages: Vec<Stage>,
    pub sensors: Vec<Sensor>,
    pub critical: CriticalStep,
    pub vtk: bool,
    pub frame_every: u64,
    pub history_every: u64,
    pub gravity: [f64; 2],
    /// Porosity and coordination of each region as built.
    pub regions: Vec<(String, packing::PackingStats)>,
    /// The names behind the `region` codes of the outputs: regions, members, then bars.
    pub region_names: Vec<String>,
    #[serde(with = "crate::checkpoint::json_text")]
    pub motions: Vec<serde_json::Value>,
}

/// Rayleigh coefficients from a ratio and two frequencies, checked.
fn rayleigh(at: &str, r: &RayleighSpec) -> Result<Damping> {
    if !(r.ratio > 0.0 && r.ratio < 1.0) {
        return Err(Error::input(format!("{at}.ratio"), r.ratio, "must be in (0, 1)"));
    }
    let [f1, f2] = r.frequencies;
    if !(f1 > 0.0 && f2 > f1 && f2.is_finite()) {
        return Err(Error::input(format!("{at}.frequencies"), format!("[{f1}, {f2}]"), "need 0 < f1 < f2 (Hz)"));
    }
    Ok(Damping::rayleigh(r.ratio, f1, f2))
}

impl CaseFile {
    /// The per-element damping of a stage with `region_damping` or `damping_relative_to`: the
    /// stage's own α, β everywhere, replaced on the elements each entry names.
    fn damping_field(&self, at: &str, s: &StageSpec, base: &Damping, sim: &mut Simulation, group_refs: &[&str]) -> Result<Option<crate::simulation::DampingField>> {
        if s.region_damping.is_empty() && s.damping_relative_to.is_none() {
            return Ok(None);
        }
        let n = sim.model.elements.len();
        let mut field = crate::simulation::DampingField {
            alpha: vec![base.mass_proportional; n],
            sqrt_beta: vec![base.stiffness_proportional.sqrt(); n],
            relative_to: Vec::new(),
        };
        let mut owner: Vec<Option<usize>> = vec![None; n];
        for (k, r) in s.region_damping.iter().enumerate() {
            let here = format!("{at}.region_damping[{k}]");
            let d = match (&r.rayleigh, r.mass_damping) {
                (Some(ray), None) => rayleigh(&format!("{here}.rayleigh"), ray)?,
                (None, Some(a)) if a >= 0.0 && a.is_finite() => Damping { mass_proportional: a, ..Damping::default() },
                (None, Some(a)) => return Err(Error::input(format!("{here}.mass_damping"), a, "must be >= 0 (1/s)")),
                _ => return Err(Error::input(format!("{here}.rayleigh"), "(missing)", "give exactly one of rayleigh or mass_damping")),
            };
            if r.regions.is_empty() {
                return Err(Error::input(format!("{here}.regions"), "[]", "name at least one region, member or group"));
            }
            for name in &r.regions {
                let g = lookup(format!("{here}.regions"), name, group_refs)?;
                for &i in &sim.model.groups.members[g] {
                    let i = i as usize;
                    if let Some(other) = owner[i].filter(|&o| o != k) {
                        return Err(Error::input(format!("{here}.regions"), name, format!("element {i} is already damped by {at}.region_damping[{other}]; name each element once")));
                    }
                    owner[i] = Some(k);
                    field.alpha[i] = d.mass_proportional;
                    field.sqrt_beta[i] = d.stiffness_proportional.sqrt();
                }
            }
        }
        if let Some(name) = &s.damping_relative_to {
            let g = lookup(format!("{at}.damping_relative_to"), name, group_refs)?;
            field.relative_to = sim.model.groups.members[g].clone();
        }
        Ok(Some(field))
    }
}

/// The most steps a run may take (all stages): 1e12 steps is years of computing, and keeps every
/// count and product of counts far inside u64.
const MAX_STEPS: u64 = 1_000_000_000_000;

impl Prepared {
    /// Apply a stage's damping, gravity (or its ramp), breakage and walls to the simulation.
    pub fn enter_stage(&mut self, stage: &Stage) {
        let sim = &mut self.sim;
        sim.damping = stage.damping;
        sim.damping_field.clone_from(&stage.damping_field);
        match (stage.gravity, stage.gravity_ramp) {
            (true, Some(ramp)) => sim.ramp_gravity(self.gravity, ramp),
            (true, None) => sim.set_gravity(self.gravity),
            (false, _) => sim.set_gravity([0.0, 0.0]),
        }
        sim.breakage = stage.breakage;
        sim.stage_start.clone_from(&sim.model.elements.position);
        let walls = stage.walls.clone();
        sim.set_active_walls(&|name| walls.as_ref().map_or(true, |w| w.iter().any(|n| n == name)));
    }
}

fn positive(field: String, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::input(field, v, "must be a finite number > 0"))
    }
}

/// Whether a step `dt` moves a run on: one that underflows (safety 5e-324, a critical step of
/// 1e-320 s) or is a vanishing fraction of the critical step would freeze time.
pub fn step_advances(dt: f64, dt_critical: f64) -> bool {
    dt > 0.0 && dt >= 1e-15 * dt_critical.min(1.0)
}

/// Documented range of every Young's modulus (Pa): far beyond any solid's, a stiffness makes
/// ω_max = √(k/m) overflow or the step underflow, and the run is unstable from its first step.
const MODULUS_RANGE: [f64; 2] = [1e-6, 1e14];
/// Documented range of every density (kg/m³), for the same reason.
const DENSITY_RANGE: [f64; 2] = [1e-6, 1e8];

fn in_range(field: String, v: f64, [lo, hi]: [f64; 2], unit: &str) -> Result<()> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Error::input(field, v, format!("outside the documented range [{lo:e}, {hi:e}] {unit}")))
    }
}

fn finite_all(field: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(Error::input(format!("{field}[{k}]"), values[k], "must be finite")),
        None => Ok(()),
    }
}

/// Longest name, in bytes: `sensor_<name>.csv`, `spectra_<name>.png`, … stay well inside a file
/// name's 255 bytes.
const MAX_NAME_BYTES: usize = 100;

/// Names are echoed on one line, and sensor, region, member, bars and group names become file
/// names (`sensor_<name>.csv`) or may: no path separator or `..` there (a file outside `--out`),
/// no control or line-separator character anywhere, at most [`MAX_NAME_BYTES`].
fn check_name(field: String, name: &str, file_name: bool) -> Result<()> {
    let rule = if name.chars().any(|c| c.is_control() || matches!(c, '\u{2028}' | '\u{2029}')) {
        "must not contain NUL or another control or line-separator character"
    } else if file_name && name.contains(['/', '\\']) {
        "must not contain / or \\: it becomes part of a file name"
    } else if file_name && name.contains("..") {
        "must not contain `..`: it becomes part of a file name"
    } else if name.len() > MAX_NAME_BYTES {
        "longer than 100 bytes"
    } else {
        return Ok(());
    };
    Err(Error::input(field, format!("\"{}\"", crate::error::escape_controls(name)), rule))
}

impl CaseFile {
    /// Every name of the case, before anything is built.
    fn check_names(&self) -> Result<()> {
        let all = [
            ("sensor", true, self.sensor.iter().map(|s| s.name.as_str()).collect::<Vec<_>>()),
            ("region", true, self.region.iter().map(|r| r.name.as_str()).collect()),
            ("member", true, self.member.iter().map(|m| m.name.as_str()).collect()),
            ("bars", true, self.bars.iter().map(|b| b.name.as_str()).collect()),
            ("group", true, self.group.iter().map(|g| g.name.as_str()).collect()),
            ("material", false, self.material.iter().map(|m| m.name.as_str()).collect()),
            ("wall", false, self.wall.iter().map(|w| w.name.as_str()).collect()),
            ("stage", false, self.stage.iter().map(|s| s.name.as_str()).collect()),
        ];
        for (what, file_name, names) in all {
            for (k, name) in names.into_iter().enumerate() {
                check_name(format!("{what}[{k}].name"), name, file_name)?;
            }
        }
        Ok(())
    }
}

/// The most elements a model is built with unless the case asks for more (`[model] allow_large
/// = true`, or `exdem check/run --allow-large`): about 5 GiB (see `BYTES_PER_ELEMENT`), a set-up
/// of minutes and some 0.4 s a step on a 2-core, 24 GiB machine.
pub const MAX_ELEMENTS: f64 = 2e6;
/// Peak memory of a run per element, rounded up from 2.2 kB measured (`exdem.run` of 2e5
/// elements with the elastic-wave law and its links).
const BYTES_PER_ELEMENT: f64 = 2560.0;
/// The most cells of the contact grid (side 2 r_max, over the bounding box at set-up) without
/// `allow_large`: each cell costs 16 bytes at every rebuild of the contact list, so a few
/// elements far apart would otherwise ask for terabytes.
pub const MAX_GRID_CELLS: f64 = 1e8;
const BYTES_PER_CELL: f64 = 16.0;
/// Documented ranges: every coordinate and length (m), velocity (m/s) and acceleration (m/s²)
/// of a case lies within ± these.
pub const MAX_COORDINATE: f64 = 1e7;
pub const MAX_SPEED: f64 = 1e5;
pub const MAX_ACCELERATION: f64 = 1e6;

/// What one table of the case adds to the model, estimated from its geometry alone.
struct Part {
    /// The key that sets its element count, and that key's value.
    field: String,
    value: String,
    /// The key that places it (for a contact grid too large).
    place: String,
    elements: f64,
    /// [x0, z0, x1, z1]
    bbox: Option<[f64; 4]>,
    rmax: f64,
}

fn bbox_of(points: impl IntoIterator<Item = [f64; 2]>, grow: f64) -> Option<[f64; 4]> {
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for p in points.into_iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
        b = [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])];
    }
    let grow = if grow.is_finite() { grow.max(0.0) } else { 0.0 };
    (b[0] <= b[2]).then(|| [b[0] - grow, b[1] - grow, b[2] + grow, b[3] + grow])
}

fn union(a: Option<[f64; 4]>, b: Option<[f64; 4]>) -> Option<[f64; 4]> {
    match (a, b) {
        (Some(a), Some(b)) => Some([a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])]),
        (a, b) => a.or(b),
    }
}

/// Cells of a contact grid of side `cell` over `bbox`.
fn grid_cells(bbox: Option<[f64; 4]>, cell: f64) -> f64 {
    bbox.map_or(0.0, |b| ((b[2] - b[0]) / cell + 1.0).floor() * ((b[3] - b[1]) / cell + 1.0).floor())
}

/// A count that is not a finite number ≥ 0 (a parameter the build refuses anyway) counts nothing.
fn count(x: f64) -> f64 {
    if x.is_finite() && x > 0.0 { x } else { 0.0 }
}

fn region_part(r: &RegionSpec) -> Part {
    let at = format!("region[{}]", r.name);
    let (outline, place) = match (&r.rectangle, &r.polygon) {
        (Some([x0, z0, x1, z1]), _) => (vec![[*x0, *z0], [*x1, *z0], [*x1, *z1], [*x0, *z1]], "rectangle"),
        (None, Some(v)) => (v.clone(), "polygon"),
        _ => (Vec::new(), "x"),
    };
    let area = packing::shoelace(&outline).abs();
    let (field, value, elements, rmax) = match r.packing {
        PackingKind::Hexagonal | PackingKind::Square => {
            let radius = r.radius.unwrap_or(f64::NAN);
            let cell = if r.packing == PackingKind::Hexagonal { 2.0 * 3f64.sqrt() } else { 4.0 } * radius * radius;
            ("radius", radius.to_string(), area / cell, radius)
        }
        PackingKind::Random => {
            let (a, b, porosity) = (r.rmin.unwrap_or(f64::NAN), r.rmax.unwrap_or(f64::NAN), r.porosity.unwrap_or(f64::NAN));
            // The mean of r² over the radius distribution.
            let r2 = match r.distribution {
                Some(DistributionSpec::UniformArea) => 0.5 * (a * a + b * b),
                _ => (a * a + a * b + b * b) / 3.0,
            };
            let fill = if porosity > 0.0 && porosity < 1.0 { 1.0 - porosity } else { f64::NAN };
            ("rmin", a.to_string(), fill * area / (std::f64::consts::PI * r2), b)
        }
        PackingKind::Explicit => {
            let n = [&r.x, &r.z, &r.r].iter().map(|v| v.as_ref().map_or(0, Vec::len)).max().unwrap_or(0);
            let rmax = r.r.iter().flatten().copied().filter(|v| v.is_finite()).fold(0.0, f64::max);
            let centres = r.x.iter().flatten().zip(r.z.iter().flatten()).map(|(&x, &z)| [x, z]);
            let bbox = bbox_of(centres, rmax);
            return Part { field: format!("{at}.x"), value: format!("{n} elements"), place: format!("{at}.x"), elements: n as f64, bbox, rmax };
        }
    };
    let rmax = count(rmax);
    Part { field: format!("{at}.{field}"), value, place: format!("{at}.{place}"), elements: count(elements), bbox: bbox_of(outline, 0.0), rmax }
}

fn member_part(m: &MemberSpec) -> Part {
    let at = format!("member[{}]", m.name);
    let rows = m.rows as f64;
    let r = m.depth / (rows * 3f64.sqrt());
    // As Member::validate counts: (L / 2r + 1) elements in each row of each piece.
    let elements: f64 = m.points.windows(2).map(|w| (norm(sub(w[1], w[0])) / (2.0 * r) + 1.0) * rows).sum();
    // Rows set the count (it grows with rows²) unless there are the fewest: then the length.
    let (field, value) = if m.rows > 2 { ("rows", m.rows.to_string()) } else { ("points", format!("{} points", m.points.len())) };
    let bbox = bbox_of(m.points.iter().copied(), 0.5 * m.depth);
    Part { field: format!("{at}.{field}"), value, place: format!("{at}.points"), elements: count(elements), bbox, rmax: count(r) }
}

fn bars_part(b: &BarsSpec, host_rmax: f64) -> Part {
    let at = format!("bars[{}]", b.name);
    let length: f64 = b.axis.windows(2).map(|w| norm(sub(w[1], w[0]))).sum();
    let spacing = b.node_spacing.unwrap_or(2.0 * host_rmax);
    let along = if b.longitudinal.is_some() { 2.0 * (length / spacing + 1.0) } else { 0.0 };
    let across = b.transverse.map_or(0.0, |t| count(length / t.spacing + 1.0) * count(b.depth / spacing + 1.0));
    let (field, value) = match b.transverse {
        Some(t) if across > along => ("transverse.spacing", t.spacing.to_string()),
        _ => ("node_spacing", spacing.to_string()),
    };
    Part { field: format!("{at}.{field}"), value, place: format!("{at}.axis"), elements: count(along) + count(across), bbox: bbox_of(b.axis.iter().copied(), 0.5 * b.depth), rmax: 0.0 }
}

/// The first value of `values` whose size is above `limit` (non-finite ones are left to the
/// checks that say "must be finite").
fn within(field: &str, values: &[f64], limit: f64, unit: &str) -> Result<()> {
    match values.iter().position(|v| v.is_finite() && v.abs() > limit) {
        Some(k) => Err(Error::input(format!("{field}[{k}]"), values[k], format!("outside the documented range ±{limit:e} {unit}"))),
        None => Ok(()),
    }
}

/// As [`within`], for a single value (its field without an index).
fn within_one(field: String, value: Option<f64>, limit: f64, unit: &str) -> Result<()> {
    match value {
        Some(v) if v.is_finite() && v.abs() > limit => Err(Error::input(field, v, format!("outside the documented range ±{limit:e} {unit}"))),
        _ => Ok(()),
    }
}

impl CaseFile {
    /// Every coordinate and length of the geometry, velocity and acceleration of the case inside
    /// its documented range, before anything is built (sensor points and group boxes select
    /// among the elements and have their own rules): beyond it a model overflows (a contact grid of 10^300
    /// cells, positions that lose every digit of a displacement).
    fn check_ranges(&self) -> Result<()> {
        let (m, speed, accel) = ("m", "m/s", "m/s²");
        within("model.gravity", &self.model.gravity, MAX_ACCELERATION, accel)?;
        for r in &self.region {
            let at = format!("region[{}]", r.name);
            within(&format!("{at}.rectangle"), r.rectangle.as_ref().map_or(&[][..], |v| &v[..]), MAX_COORDINATE, m)?;
            within(&format!("{at}.polygon"), &r.polygon.iter().flatten().flatten().copied().collect::<Vec<_>>(), MAX_COORDINATE, m)?;
            for (k, h) in r.holes.iter().enumerate() {
                within(&format!("{at}.holes[{k}]"), &h.concat(), MAX_COORDINATE, m)?;
            }
            for (key, v) in [("x", &r.x), ("z", &r.z), ("r", &r.r)] {
                within(&format!("{at}.{key}"), v.as_deref().unwrap_or(&[]), MAX_COORDINATE, m)?;
            }
            for (key, v) in [("radius", r.radius), ("rmin", r.rmin), ("rmax", r.rmax)] {
                within_one(format!("{at}.{key}"), v, MAX_COORDINATE, m)?;
            }
        }
        for p in &self.member {
            within(&format!("member[{}].points", p.name), &p.points.concat(), MAX_COORDINATE, m)?;
            within_one(format!("member[{}].depth", p.name), Some(p.depth), MAX_COORDINATE, m)?;
        }
        for b in &self.bars {
            within(&format!("bars[{}].axis", b.name), &b.axis.concat(), MAX_COORDINATE, m)?;
            within_one(format!("bars[{}].depth", b.name), Some(b.depth), MAX_COORDINATE, m)?;
        }
        for w in &self.wall {
            let at = format!("wall[{}]", w.name);
            within(&format!("{at}.from"), &w.from, MAX_COORDINATE, m)?;
            within(&format!("{at}.to"), &w.to, MAX_COORDINATE, m)?;
            within(&format!("{at}.velocity"), &w.velocity, MAX_SPEED, speed)?;
        }
        for (k, b) in self.bc.iter().enumerate() {
            let (limit, unit) = match b.kind {
                BcKind::Fixed => continue,
                BcKind::Velocity => (MAX_SPEED, speed),
                BcKind::Acceleration => (MAX_ACCELERATION, accel),
            };
            within_one(format!("bc[{k}].value"), b.value, limit, unit)?;
            within_one(format!("bc[{k}].sine.amplitude"), b.sine.as_ref().map(|s| s.amplitude), limit, unit)?;
            within(&format!("bc[{k}].table.value"), b.table.as_ref().map_or(&[][..], |t| &t.value), limit, unit)?;
        }
        for (k, a) in self.absorbing.iter().enumerate() {
            for (key, t) in [("input_x", &a.input_x), ("input_z", &a.input_z)] {
                within(&format!("absorbing[{k}].{key}.value"), t.as_ref().map_or(&[][..], |t| &t.value), MAX_SPEED, speed)?;
            }
        }
        Ok(())
    }

    /// Elements, memory and contact grid estimated from the geometry before anything is built;
    /// above `MAX_ELEMENTS` or `MAX_GRID_CELLS` an error naming the key that sets the size,
    /// unless the case sets `model.allow_large` (or the environment `EXDEM_ALLOW_LARGE=1`,
    /// which `exdem check/run --allow-large` set).
    fn check_size(&self) -> Result<()> {
        if self.model.allow_large || std::env::var("EXDEM_ALLOW_LARGE").is_ok_and(|v| v == "1") {
            return Ok(());
        }
        let Sized { parts, estimate: SizeEstimate { elements, grid_cells: cells, memory_gib }, cell, bbox } = self.sized();
        let gib = if memory_gib < 1e4 { format!("{memory_gib:.1}") } else { format!("{memory_gib:.3e}") };
        let ask = "set [model] allow_large = true (or exdem check/run --allow-large) to build it";
        if elements > MAX_ELEMENTS {
            let big = parts.iter().max_by(|a, b| a.elements.total_cmp(&b.elements)).expect("elements come from parts");
            let rule = format!(
                "the model would have about {elements:.3e} elements ({:.3e} of them here), about {gib} GiB; more than the {MAX_ELEMENTS:e} elements exdem builds unless asked: {ask}",
                big.elements
            );
            return Err(Error::input(big.field.clone(), &big.value, rule));
        }
        if cells > MAX_GRID_CELLS {
            // The part far from the rest: the one whose centre lies farthest from the elements' mean.
            let centre = |b: [f64; 4]| [0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])];
            let placed: Vec<(&Part, [f64; 2])> = parts.iter().filter_map(|p| p.bbox.filter(|_| p.elements > 0.0).map(|b| (p, centre(b)))).collect();
            let mean = [0, 1].map(|d| placed.iter().map(|(p, c)| p.elements * c[d]).sum::<f64>() / elements);
            let distance = |c: &[f64; 2]| (c[0] - mean[0]).hypot(c[1] - mean[1]);
            let (p, _) = placed.iter().max_by(|a, b| distance(&a.1).total_cmp(&distance(&b.1))).expect("a grid has placed parts");
            let [x0, z0, x1, z1] = p.bbox.unwrap_or_default();
            let b = bbox.unwrap_or_default();
            let rule = format!(
                "with the rest of the model the bounding box is {:.4e} x {:.4e} m, a contact grid of about {cells:.3e} cells of 2 r_max = {cell:.3e} m ({gib} GiB); more than the {MAX_GRID_CELLS:e} cells exdem builds unless asked: bring the parts together, or {ask}",
                b[2] - b[0],
                b[3] - b[1]
            );
            return Err(Error::input(p.place.clone(), format!("[{x0:.4e}, {z0:.4e}] to [{x1:.4e}, {z1:.4e}] m"), rule));
        }
        Ok(())
    }
}

/// A model's size estimated from its geometry alone, before anything is built (`exdem check`
/// prints it; above [`MAX_ELEMENTS`] or [`MAX_GRID_CELLS`] the model is refused unless allowed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SizeEstimate {
    pub elements: f64,
    pub grid_cells: f64,
    pub memory_gib: f64,
}

/// The estimate with what it was made of: the parts, the contact grid's cell and box.
struct Sized {
    parts: Vec<Part>,
    estimate: SizeEstimate,
    cell: f64,
    bbox: Option<[f64; 4]>,
}

impl CaseFile {
    pub fn size_estimate(&self) -> SizeEstimate {
        self.sized().estimate
    }

    fn sized(&self) -> Sized {
        let mut parts: Vec<Part> = self.region.iter().map(region_part).collect();
        parts.extend(self.member.iter().map(member_part));
        for b in &self.bars {
            let host = self.region.iter().position(|r| r.name == b.region).map_or(0.0, |k| parts[k].rmax);
            parts.push(bars_part(b, host));
        }
        let elements: f64 = parts.iter().map(|p| p.elements).sum();
        let cell = 2.0 * parts.iter().filter(|p| p.elements > 0.0).map(|p| p.rmax).fold(0.0, f64::max);
        // The contact grid spans the elements' bounding box (walls are not in it).
        let bbox = parts.iter().filter(|p| p.elements > 0.0).fold(None, |b, p| union(b, p.bbox));
        let grid_cells = if cell > 0.0 { grid_cells(bbox, cell) } else { 0.0 };
        let memory_gib = (elements * BYTES_PER_ELEMENT + grid_cells * BYTES_PER_CELL) / 2f64.powi(30);
        Sized { parts, estimate: SizeEstimate { elements, grid_cells, memory_gib }, cell, bbox }
    }
}

fn unique<'a>(what: &str, names: impl Iterator<Item = &'a str>) -> Result<()> {
    let mut seen = std::collections::HashSet::new();
    for n in names {
        if n.is_empty() {
            return Err(Error::input(format!("{what}.name"), "\"\"", "names must not be empty"));
        }
        if !seen.insert(n) {
            return Err(Error::input(format!("{what}[{n}].name"), n, "names must be unique"));
        }
    }
    Ok(())
}

fn lookup(field: String, name: &str, names: &[&str]) -> Result<usize> {
    names.iter().position(|n| *n == name).ok_or_else(|| {
        let hint = closest(name, names).map(|s| format!("; did you mean `{s}`?")).unwrap_or_default();
        Error::input(field, name, format!("no such name; defined: {}{hint}", names.join(", ")))
    })
}

fn region_domain(at: &str, r: &RegionSpec) -> Result<Option<Polygon>> {
    let poly = match (&r.rectangle, &r.polygon) {
        (Some(_), Some(_)) => return Err(Error::input(format!("{at}.polygon"), "both given", "give either rectangle or polygon")),
        (Some([x0, z0, x1, z1]), None) => {
            finite_all(&format!("{at}.rectangle"), &[*x0, *z0, *x1, *z1])?;
            if !(x1 > x0 && z1 > z0) {
                return Err(Error::input(format!("{at}.rectangle"), format!("[{x0}, {z0}, {x1}, {z1}]"), "needs x1 > x0 and z1 > z0"));
            }
            Polygon::rectangle(*x0, *z0, *x1, *z1)
        }
        (None, Some(v)) => {
            let poly = Polygon { vertices: v.clone(), holes: Vec::new() };
            poly.validate().map_err(|m| Error::input(format!("{at}.polygon"), format!("{} vertices", v.len()), m))?;
            poly
        }
        (None, None) if r.holes.is_empty() => return Ok(None),
        (None, None) => return Err(Error::input(format!("{at}.holes"), format!("{} holes", r.holes.len()), "holes need a rectangle or polygon to cut them from")),
    };
    if r.holes.is_empty() {
        return Ok(Some(poly));
    }
    for (k, h) in r.holes.iter().enumerate() {
        finite_all(&format!("{at}.holes[{k}]"), &h.iter().flatten().copied().collect::<Vec<_>>())?;
    }
    let poly = Polygon { holes: r.holes.iter().map(|h| Polygon { vertices: h.clone(), holes: Vec::new() }).collect(), ..poly };
    poly.validate_with_holes().map_err(|m| Error::input(format!("{at}.holes"), format!("{} holes", r.holes.len()), m))?;
    Ok(Some(poly))
}

fn region_discs(at: &str, r: &RegionSpec, domain: Option<&Polygon>) -> Result<Vec<Disc>> {
    let need_domain = || domain.ok_or_else(|| Error::input(format!("{at}.rectangle"), "(missing)", "this packing needs a rectangle or polygon"));
    let need = |name: &str, v: Option<f64>| v.ok_or_else(|| Error::input(format!("{at}.{name}"), "(missing)", format!("required for packing = {:?}", r.packing).to_lowercase()));
    let wrap = |m: String| {
        // Packing messages start with the field name they concern, e.g. "packing.porosity = …".
        match m.split_once(" = ") {
            Some((f, rest)) if f.starts_with("packing.") => {
                let (value, rule) = rest.split_once(": ").unwrap_or((rest, ""));
                Error::input(format!("{at}.{}", &f["packing.".len()..]), value, rule.to_string())
            }
            _ => Error::input(at.to_string(), "packing", m),
        }
    };
    let discs = match r.packing {
        PackingKind::Hexagonal | PackingKind::Square => {
            let radius = positive(format!("{at}.radius"), need("radius", r.radius)?)?;
            let kind = if r.packing == PackingKind::Hexagonal { Lattice::Hexagonal } else { Lattice::Square };
            packing::lattice(need_domain()?, kind, radius).map_err(wrap)?
        }
        PackingKind::Random => {
            let spec = RandomSpec {
                rmin: need("rmin", r.rmin)?,
                rmax: need("rmax", r.rmax)?,
                distribution: match r.distribution.unwrap_or(DistributionSpec::Uniform) {
                    DistributionSpec::Uniform => RadiusDistribution::Uniform,
                    DistributionSpec::UniformArea => RadiusDistribution::UniformArea,
                },
                porosity: need("porosity", r.porosity)?,
                seed: r.seed,
                overlap_tolerance: r.overlap_tolerance,
            };
            packing::random(need_domain()?, &spec).map_err(wrap)?
        }
        PackingKind::Explicit => {
            let (x, z, rad) = match (&r.x, &r.z, &r.r) {
                (Some(x), Some(z), Some(rad)) => (x, z, rad),
                _ => return Err(Error::input(format!("{at}.x"), "(missing)", "an explicit packing needs x, z and r arrays")),
            };
            if x.len() != z.len() || x.len() != rad.len() {
                return Err(Error::input(format!("{at}.r"), format!("{} x, {} z, {} r", x.len(), z.len(), rad.len()), "x, z and r must have the same length"));
            }
            finite_all(&format!("{at}.x"), x)?;
            finite_all(&format!("{at}.z"), z)?;
            for (k, &rk) in rad.iter().enumerate() {
                positive(format!("{at}.r[{k}]"), rk)?;
            }
            (0..x.len()).map(|k| Disc { x: x[k], z: z[k], r: rad[k] }).collect()
        }
    };
    if discs.is_empty() {
        return Err(Error::input(format!("{at}.packing"), format!("{:?}", r.packing).to_lowercase(), "the region holds no element; make it larger or the discs smaller"));
    }
    Ok(discs)
}

fn select_group(at: &str, g: &GroupSpec, model: &Model, region_names: &[&str]) -> Result<Vec<u32>> {
    let e = &model.elements;
    if g.region.is_none() && g.bbox.is_none() && g.nearest.is_none() && g.elements.is_none() {
        return Err(Error::input(format!("{at}"), &g.name, "a group needs at least one of region, box, nearest, elements"));
    }
    let mut members: Vec<u32> = match &g.elements {
        Some(list) => {
            if let Some(&bad) = list.iter().find(|&&i| i as usize >= e.len()) {
                return Err(Error::input(format!("{at}.elements"), bad, format!("element index out of range (the model has {} elements)", e.len())));
            }
            list.clone()
        }
        None => (0..e.len() as u32).collect(),
    };
    if let Some(name) = &g.region {
        let r = lookup(format!("{at}.region"), name, region_names)? as u32;
        members.retain(|&i| e.region[i as usize] == r);
    }
    if let Some([x0, z0, x1, z1]) = g.bbox {
        members.retain(|&i| {
            let p = e.position[i as usize];
            p[0] >= x0 && p[0] <= x1 && p[1] >= z0 && p[1] <= z1
        });
    }
    if let Some(p) = g.nearest {
        let d2 = |i: u32| {
            let q = e.position[i as usize];
            (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)
        };
        members = members.into_iter().min_by(|&a, &b| d2(a).total_cmp(&d2(b))).into_iter().collect();
    }
    if members.is_empty() {
        return Err(Error::input(format!("{at}"), &g.name, "the selection is empty: no element matches region/box/nearest"));
    }
    Ok(members)
}

fn prescription(at: &str, b: &BcSpec) -> Result<Prescription> {
    let given = [b.value.is_some(), b.sine.is_some(), b.table.is_some()].iter().filter(|x| **x).count();
    let function = || -> Result<TimeFunction> {
        if given != 1 {
            return Err(Error::input(format!("{at}.value"), format!("{given} given"), "give exactly one of value, sine, table for a velocity or acceleration"));
        }
        let f = if let Some(v) = b.value {
            TimeFunction::Constant(v)
        } else if let Some(s) = &b.sine {
            TimeFunction::Sine { amplitude: s.amplitude, frequency: s.frequency, phase: s.phase }
        } else {
            let t = b.table.as_ref().unwrap();
            TimeFunction::Table { time: t.time.clone(), value: t.value.clone() }
        };
        f.validate(at)?;
        Ok(f)
    };
    Ok(match b.kind {
        BcKind::Fixed => {
            if given != 0 {
                return Err(Error::input(format!("{at}.value"), "given", "a fixed condition takes no value"));
            }
            Prescription::Fixed
        }
        BcKind::Velocity => Prescription::Velocity(function()?),
        BcKind::Acceleration => Prescription::Acceleration(function()?),
    })
}

/// An error from a message "key = value: rule" of a table at `at` (`fallback` when it names no key).
fn keyed_error(at: &str, fallback: &str, message: &str) -> Error {
    let (key, rest) = message.split_once(" = ").unwrap_or((fallback, message));
    let (value, rule) = rest.split_once(": ").unwrap_or((rest, ""));
    Error::input(format!("{at}.{key}"), value, rule.to_string())
}

/// Elements of the `[[member]]` tables, joined where they meet, with groups `<name>` (all),
/// `<name>.start`, `<name>.end` (the end faces: a fixed support) and `<name>.start_centre`,
/// `<name>.end_centre` (the face element on the centreline point: a pinned support); an end that
/// lies in an earlier member is a joint and gets no groups.
/// Returns the reinforcing bars (element pair, bar area) of members with `bar_area`.
fn add_members(specs: &[MemberSpec], model: &mut Model, first_region: usize, material_names: &[&str]) -> Result<Vec<([u32; 2], f64)>> {
    unique("member", specs.iter().map(|m| m.name.as_str()))?;
    let mut layout = Layout::default();
    let mut bars = Vec::new();
    // Layout indices count the member elements in build order, after the regions' elements.
    let first = model.elements.len() as u32;
    for (k, spec) in specs.iter().enumerate() {
        let at = format!("member[{}]", spec.name);
        let mat = lookup(format!("{at}.material"), &spec.material, material_names)?;
        let member = Member { name: spec.name.clone(), points: spec.points.clone(), depth: spec.depth, rows: spec.rows };
        member.validate().map_err(|m| keyed_error(&at, "points", &m))?;
        let built = member.build(&mut layout);
        let base = model.elements.len() as u32;
        let rho = model.materials[mat].density;
        for (d, a) in built.discs.iter().zip(&built.areas) {
            model.elements.push([d.x, d.z], d.r, *a, mat as u32, (first_region + k) as u32, rho, model.depth);
        }
        let ids = |set: &[usize]| set.iter().map(|&i| base + i as u32).collect::<Vec<u32>>();
        if let Some(area) = spec.bar_area {
            let area = positive(format!("{at}.bar_area"), area)?;
            bars.extend(built.bars.iter().map(|b| ([first + b[0] as u32, first + b[1] as u32], area)));
        }
        model.groups.add(&spec.name, (base..model.elements.len() as u32).collect())?;
        // An end inside an earlier member is a joint: its face was dropped and it has no groups.
        for (end, face, centre) in [("start", &built.start_face, built.start_centre), ("end", &built.end_face, built.end_centre)] {
            if !face.is_empty() {
                model.groups.add(&format!("{}.{end}", spec.name), ids(face))?;
                model.groups.add(&format!("{}.{end}_centre", spec.name), ids(&[centre]))?;
            }
        }
    }
    Ok(bars)
}

/// Nodes of the `[[bars]]` along their polylines, as elements of region `first_region + k`,
/// with their host triangles; groups `<name>`, `<name>.start`, `<name>.end`.
fn place_bars(specs: &[BarsSpec], law: &BarsLawSpec, model: &mut Model, region_names: &[&str], first_region: usize) -> Result<Vec<Bar>> {
    unique("bars", specs.iter().map(|b| b.name.as_str()))?;
    let mut bars = Vec::new();
    for (k, spec) in specs.iter().enumerate() {
        let at = format!("bars[{}]", spec.name);
        let host_region = lookup(format!("{at}.region"), &spec.region, region_names)? as u32;
        if spec.axis.len() < 2 {
            return Err(Error::input(format!("{at}.axis"), format!("{} points", spec.axis.len()), "an axis needs at least two points"));
        }
        finite_all(&format!("{at}.axis"), &spec.axis.concat())?;
        let depth = positive(format!("{at}.depth"), spec.depth)?;
        if !(spec.cover > 0.0 && spec.cover < 0.5 * depth) {
            return Err(Error::input(format!("{at}.cover"), spec.cover, format!("must be > 0 and less than half the depth ({})", 0.5 * depth)));
        }
        let e = &model.elements;
        let candidate: Vec<bool> = (0..e.len()).map(|i| e.region[i] == host_region && !e.bar_node[i]).collect();
        let diameter = 2.0 * (0..e.len()).filter(|&i| candidate[i]).map(|i| e.radius[i]).fold(0.0, f64::max);
        let spacing = match spec.node_spacing {
            Some(s) => positive(format!("{at}.node_spacing"), s)?,
            None => diameter,
        };
        // Polylines: the two faces' bars along the axis, then each stirrup layer across it.
        let mut lines: Vec<(Vec<[f64; 2]>, f64, f64, &str)> = Vec::new();
        let offset = 0.5 * depth - spec.cover;
        let pieces: Vec<([f64; 2], [f64; 2])> = spec.axis.windows(2).map(|w| (w[0], w[1])).collect();
        for (p, q) in &pieces {
            if norm(sub(*q, *p)) == 0.0 {
                return Err(Error::input(format!("{at}.axis"), format!("{p:?}"), "two consecutive points coincide"));
            }
        }
        let normal_of = |(p, q): &([f64; 2], [f64; 2])| {
            let d = sub(*q, *p);
            perp(scale(d, 1.0 / norm(d)))
        };
        if let Some(l) = spec.longitudinal {
            positive(format!("{at}.longitudinal.area"), l.area)?;
            positive(format!("{at}.longitudinal.diameter"), l.diameter)?;
            for side in [-1.0, 1.0] {
                // Offset polyline: each point moved along the mean normal of its pieces.
                let points = (0..spec.axis.len())
                    .map(|m| {
                        let n = match (m.checked_sub(1).map(|a| normal_of(&pieces[a])), pieces.get(m).map(normal_of)) {
                            (Some(a), Some(b)) => {
                                let mean = add(a, b);
                                scale(mean, 1.0 / dot(mean, a))
                            }
                            (Some(a), None) | (None, Some(a)) => a,
                            (None, None) => unreachable!("an axis has at least two points"),
                        };
                        add(spec.axis[m], scale(n, side * offset))
                    })
                    .collect();
                lines.push((points, l.area, l.diameter, "longitudinal"));
            }
        }
        if let Some(t) = spec.transverse {
            positive(format!("{at}.transverse.area"), t.area)?;
            positive(format!("{at}.transverse.diameter"), t.diameter)?;
            let pitch = positive(format!("{at}.transverse.spacing"), t.spacing)?;
            for piece in &pieces {
                let (p, q) = *piece;
                let length = norm(sub(q, p));
                let (dir, n) = (scale(sub(q, p), 1.0 / length), normal_of(piece));
                let layers = (length / pitch).floor() as usize;
                if layers > 100_000 {
                    return Err(Error::input(format!("{at}.transverse.spacing"), pitch, format!("gives {layers} stirrup layers; at most 100000")));
                }
                for m in 0..layers {
                    let c = add(p, scale(dir, (m as f64 + 0.5) * length / layers as f64));
                    lines.push((vec![add(c, scale(n, -offset)), add(c, scale(n, offset))], t.area, t.diameter, "transverse"));
                }
            }
        }
        if lines.is_empty() {
            return Err(Error::input(format!("{at}.longitudinal"), "(missing)", "give longitudinal bars, transverse bars or both"));
        }
        let (mut all, mut start, mut end) = (Vec::new(), Vec::new(), Vec::new());
        for (points, area, bar_diameter, kind) in lines {
            let mut positions = vec![points[0]];
            for w in points.windows(2) {
                let length = norm(sub(w[1], w[0]));
                let count = ((length / spacing).ceil() as usize).max(1);
                if count > 1_000_000 {
                    return Err(Error::input(format!("{at}.node_spacing"), spacing, format!("gives {count} nodes on one bar; at most 1000000")));
                }
                positions.extend((1..=count).map(|m| add(w[0], scale(sub(w[1], w[0]), m as f64 / count as f64))));
            }
            let hosts = positions
                .iter()
                .map(|&p| {
                    embedded_bars::host_triangle(model, &candidate, p).ok_or_else(|| {
                        Error::input(format!("{at}.axis"), format!("{kind} bar node at ({:.4}, {:.4})", p[0], p[1]), format!("lies outside the concrete of region {}; check the axis, depth and cover", spec.region))
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            let first = model.elements.len() as u32;
            for (m, &p) in positions.iter().enumerate() {
                let share = 0.5 * (if m > 0 { norm(sub(p, positions[m - 1])) } else { 0.0 } + positions.get(m + 1).map_or(0.0, |&q| norm(sub(q, p))));
                // Mass ρ_s A_s L_k; the area argument is per model depth.
                let mat = model.elements.material[hosts[m].0[0] as usize];
                model.elements.push(p, 0.5 * bar_diameter, area * share / model.depth, mat, (first_region + k) as u32, law.density, model.depth);
                let i = model.elements.len() - 1;
                model.elements.bar_node[i] = true;
            }
            let nodes: Vec<u32> = (first..model.elements.len() as u32).collect();
            if kind == "longitudinal" {
                start.push(first);
                end.push(*nodes.last().unwrap_or(&first));
            }
            all.extend(nodes.iter().copied());
            bars.push(Bar { nodes, area, diameter: bar_diameter, hosts });
        }
        model.groups.add(&spec.name, all)?;
        // Bar nodes have no links: their rows of the links' CSR are empty.
        let links = &mut model.links;
        let last = links.offset.last().copied().unwrap_or(0);
        links.offset.resize(model.elements.len() + 1, last);
        if !start.is_empty() {
            model.groups.add(&format!("{}.start", spec.name), start)?;
            model.groups.add(&format!("{}.end", spec.name), end)?;
        }
    }
    Ok(bars)
}

/// The bond envelope: given values, the rest from fib Model Code 2010 with the host's f_c.
fn bond_law(spec: &BondSpec, compressive_strength: Option<f64>) -> Result<BondLaw> {
    let defaults = match (compressive_strength, spec.tau_max) {
        (Some(fc), _) => BondLaw::model_code_2010(fc),
        (None, Some(tau)) => BondLaw { tau_f: 0.4 * tau, ..BondLaw::model_code_2010((tau / 2.5e6).powi(2) * 1e6) },
        (None, None) => {
            return Err(Error::input("laws.bars.bond.tau_max", "(missing)", "give tau_max, or the host concrete's compressive_strength for the Model Code 2010 bond"));
        }
    };
    let law = BondLaw {
        tau_max: spec.tau_max.unwrap_or(defaults.tau_max),
        s1: spec.s1.unwrap_or(defaults.s1),
        s2: spec.s2.unwrap_or(defaults.s2),
        s3: spec.s3.unwrap_or(defaults.s3),
        alpha: spec.alpha.unwrap_or(defaults.alpha),
        tau_f: spec.tau_f.unwrap_or(0.4 * spec.tau_max.unwrap_or(defaults.tau_max)),
    };
    law.validate().map_err(|m| keyed_error("laws.bars.bond", "tau_max", &m))?;
    Ok(law)
}

/// Drop the links no link law carries when the link laws are limited to some regions: such a
/// link would only hide its pair from contact (e.g. a footing resting on the soil touches it
/// through the element springs). `scopes` has one entry per link law: `None` when the law is
/// off, `Some(None)` when it covers every element.
fn keep_carried_links(model: &mut Model, scopes: &[Option<Option<Vec<u32>>>], between: &[[u32; 2]]) {
    let on: Vec<&Option<Vec<u32>>> = scopes.iter().flatten().collect();
    if on.is_empty() || on.iter().any(|s| s.is_none()) {
        return;
    }
    let region = &model.elements.region;
    let across = |p: &[u32; 2]| crate::laws::interface::crosses(between, region[p[0] as usize], region[p[1] as usize]);
    let carried = |p: &[u32; 2]| across(p) || on.iter().flat_map(|s| s.as_ref()).any(|r| p.iter().all(|&i| r.contains(&region[i as usize])));
    let kept: Vec<[u32; 2]> = model.links.pairs.iter().filter(|p| carried(p)).copied().collect();
    if kept.len() < model.links.len() {
        model.links = Links::from_pairs(&model.elements, kept);
    }
}

/// c1, c2 per material (given, or calibrated to the material's E and ν) and the breakage mode;
/// only the materials of elements joined by links in `regions` need to be reachable and strong.
fn pore_spring_params(ps: &PoreSpringsSpec, model: &Model, regions: Option<Vec<u32>>) -> Result<PoreSpringParams> {
    let at = "laws.pore_springs";
    let linked = linked_materials(model, &regions);
    let (c1, c2) = match (ps.c1, ps.c2) {
        (Some(c1), Some(c2)) => {
            positive(format!("{at}.c1"), c1)?;
            if !(c2 >= 0.0 && c2.is_finite()) {
                return Err(Error::input(format!("{at}.c2"), c2, "must be a finite number >= 0"));
            }
            (vec![c1; model.materials.len()], vec![c2; model.materials.len()])
        }
        (None, None) => {
            let mut c = (Vec::new(), Vec::new());
            for (k, m) in model.materials.iter().enumerate() {
                // A material no pore spring joins keeps no spring constants.
                if !linked.contains(&(k as u32)) {
                    c.0.push(0.0);
                    c.1.push(0.0);
                    continue;
                }
                let target = ElasticConstants { youngs_modulus: m.youngs_modulus, poisson_ratio: m.poisson_ratio };
                let (c1, c2) = calibrate(m, target, model.plane)
                    .map_err(|why| Error::input(format!("material[{}].nu", m.name), m.poisson_ratio, format!("{why}; give laws.pore_springs.c1 and c2 explicitly or lower nu")))?;
                c.0.push(c1);
                c.1.push(c2);
            }
            c
        }
        (Some(_), None) => return Err(Error::input(format!("{at}.c2"), "(missing)", "give c1 and c2 together, or neither to calibrate them from E and nu")),
        (None, Some(_)) => return Err(Error::input(format!("{at}.c1"), "(missing)", "give c1 and c2 together, or neither to calibrate them from E and nu")),
    };
    let breakage = breakage(at, ps.breakage, ps.fracture_energy)?;
    if breakage != Breakage::None {
        need_strengths(model, &linked, at, "pore springs")?;
    }
    Ok(PoreSpringParams { c1, c2, breakage, regions })
}

impl CaseFile {
    /// Build the model, laws, conditions, time step and stages; every rule checked here.
    pub fn prepare(&self) -> Result<Prepared> {
        self.check_names()?;
        self.check_ranges()?;
        self.check_size()?;
        let spec = &self.model;
        positive("model.depth".into(), spec.depth)?;
        finite_all("model.gravity", &spec.gravity)?;
        if self.material.is_empty() {
            return Err(Error::input("material", "[]", "define at least one [[material]]"));
        }
        unique("material", self.material.iter().map(|m| m.name.as_str()))?;
        let materials: Vec<Material> = self
            .material
            .iter()
            .map(|m| {
                let mat = Material {
                    name: m.name.clone(),
                    youngs_modulus: m.e,
                    poisson_ratio: m.nu,
                    density: m.rho,
                    friction_angle: m.friction_angle,
                    cohesion: m.cohesion,
                    tensile_strength: m.tensile_strength,
                    damping_ratio: m.damping_ratio,
                    crushing: m.compressive_strength.map(|fc| Crushing {
                        strength: fc,
                        peak_strain: m.peak_strain,
                        fracture_energy: m.crushing_energy.unwrap_or_else(|| default_crushing_energy(fc)),
                        residual: m.residual_strength,
                    }),
                };
                if m.compressive_strength.is_none() && m.crushing_energy.is_some() {
                    return Err(Error::input(format!("material[{}].crushing_energy", m.name), m.crushing_energy.unwrap_or_default(), "crushing needs compressive_strength (f_c)"));
                }
                let at = format!("material[{}]", m.name);
                mat.validate(&at)?;
                in_range(format!("{at}.E"), m.e, MODULUS_RANGE, "Pa")?;
                in_range(format!("{at}.rho"), m.rho, DENSITY_RANGE, "kg/m³")?;
                Ok(mat)
            })
            .collect::<Result<_>>()?;
        let material_names: Vec<&str> = self.material.iter().map(|m| m.name.as_str()).collect();
        let mut model = Model::new(materials);
        model.depth = spec.depth;
        model.plane = match spec.plane {
            PlaneSpec::Strain => Plane::Strain,
            PlaneSpec::Stress => Plane::Stress,
        };

        if self.region.is_empty() && self.member.is_empty() {
            return Err(Error::input("region", "[]", "define at least one [[region]] or [[member]] of elements"));
        }
        unique("region", self.region.iter().map(|r| r.name.as_str()))?;
        let region_names: Vec<&str> = self.region.iter().map(|r| r.name.as_str()).collect();
        let mut regions = Vec::new();
        for (k, r) in self.region.iter().enumerate() {
            let at = format!("region[{}]", r.name);
            let mat = lookup(format!("{at}.material"), &r.material, &material_names)?;
            let domain = region_domain(&at, r)?;
            let discs = region_discs(&at, r, domain.as_ref())?;
            let areas = match (spec.tributary_area, &domain) {
                (AreaSpec::Disc, _) => discs.iter().map(|d| std::f64::consts::PI * d.r * d.r).collect(),
                (AreaSpec::Cell, Some(poly)) => packing::tributary_areas(poly, &discs),
                (AreaSpec::Cell, None) => {
                    return Err(Error::input(format!("{at}.rectangle"), "(missing)", "model.tributary_area = \"cell\" needs the region's rectangle or polygon; give one or use \"disc\""))
                }
            };
            if let Some(poly) = &domain {
                regions.push((r.name.clone(), packing::stats(poly, &discs, 0.01)));
            }
            let rho = model.materials[mat].density;
            for (d, a) in discs.iter().zip(areas) {
                if !(a > 0.0) {
                    return Err(Error::input(format!("{at}"), format!("element at ({}, {})", d.x, d.z), "its tributary area is zero: the disc lies outside the region"));
                }
                model.elements.push([d.x, d.z], d.r, a, mat as u32, k as u32, rho, spec.depth);
            }
        }
        for (k, r) in self.region.iter().enumerate() {
            let members = (0..model.elements.len() as u32).filter(|&i| model.elements.region[i as usize] == k as u32).collect();
            model.groups.add(&r.name, members)?;
        }
        let bars = add_members(&self.member, &mut model, self.region.len(), &material_names)?;

        unique("wall", self.wall.iter().map(|w| w.name.as_str()))?;
        for w in &self.wall {
            let at = format!("wall[{}]", w.name);
            finite_all(&format!("{at}.from"), &w.from)?;
            finite_all(&format!("{at}.to"), &w.to)?;
            finite_all(&format!("{at}.velocity"), &w.velocity)?;
            let material = lookup(format!("{at}.material"), &w.material, &material_names)?;
            model.walls.push(Wall { name: w.name.clone(), a: w.from, b: w.to, material, velocity: w.velocity, active: true });
        }
        model.check_walls()?;
        // An element that starts deep inside a wall would be shot out of it by a huge contact force.
        for w in &model.walls {
            let e = &model.elements;
            if let Some(i) = (0..e.len()).find(|&i| e.radius[i] - crate::contact::wall_distance(w, e.position[i]) > 0.1 * e.radius[i]) {
                let overlap = e.radius[i] - crate::contact::wall_distance(w, e.position[i]);
                return Err(Error::input(
                    format!("wall[{}]", w.name),
                    format!("{:?}–{:?}", w.a, w.b),
                    format!("element {i} at ({:.4}, {:.4}) overlaps it by {overlap:.4} m at set-up, more than 10 % of its radius {:.4} m; move the wall or the elements", e.position[i][0], e.position[i][1], e.radius[i]),
                ));
            }
        }

        for g in &self.group {
            let at = format!("group[{}]", g.name);
            if region_names.contains(&g.name.as_str()) {
                return Err(Error::input(format!("{at}.name"), &g.name, "a region of this name already defines this group"));
            }
            let members = select_group(&at, g, &model, &region_names)?;
            model.groups.add(&g.name, members)?;
        }

        if let Some(l) = &self.links {
            if !(l.gap_tolerance >= 0.0 && l.gap_tolerance < 1.0) {
                return Err(Error::input("links.gap_tolerance", l.gap_tolerance, "must be in [0, 1) (a fraction of r_i + r_j)"));
            }
            model.links = match l.rule {
                LinkRule::Gap => Links::build(&model.elements, l.gap_tolerance),
                LinkRule::Power => Links::power(&model.elements),
            };
        }

        let pore_springs = self.laws.pore_springs.as_ref().filter(|ps| ps.enabled);
        if pore_springs.is_some() && self.links.is_none() {
            model.links = Links::build(&model.elements, gap_tolerance());
        }
        // Regions and members by their region index (members follow the regions).
        let scope_names: Vec<&str> = region_names.iter().copied().chain(self.member.iter().map(|m| m.name.as_str())).collect();
        let scope = |field: &str, names: &Option<Vec<String>>| -> Result<Option<Vec<u32>>> {
            names.as_ref().map(|names| names.iter().map(|n| lookup(field.into(), n, &scope_names).map(|r| r as u32)).collect()).transpose()
        };
        let wave_law = self.laws.elastic_wave.as_ref().filter(|ew| ew.enabled);
        let wave_scope = wave_law.map(|ew| scope("laws.elastic_wave.regions", &ew.regions)).transpose()?;
        let pore_scope = pore_springs.map(|ps| scope("laws.pore_springs.regions", &ps.regions)).transpose()?;
        let between = match &self.laws.interface {
            Some(it) => it
                .between
                .iter()
                .enumerate()
                .map(|(k, [a, b])| {
                    let at = format!("laws.interface.between[{k}]");
                    let pair = [lookup(at.clone(), a, &scope_names)? as u32, lookup(at.clone(), b, &scope_names)? as u32];
                    if pair[0] == pair[1] {
                        return Err(Error::input(at, a, "an interface joins two different regions"));
                    }
                    Ok(pair)
                })
                .collect::<Result<Vec<_>>>()?,
            None => Vec::new(),
        };
        keep_carried_links(&mut model, &[wave_scope.clone(), pore_scope.clone()], &between);
        // Bar nodes come after the links, so that they take none.
        let embedded = match (&self.laws.bars, self.bars.is_empty()) {
            (Some(law), false) => Some((law, place_bars(&self.bars, law, &mut model, &region_names, self.region.len() + self.member.len())?)),
            (None, false) => return Err(Error::input("laws.bars", "(missing)", "[[bars]] need their steel in [laws.bars] (yield_stress, rupture_strain)")),
            (Some(_), true) => return Err(Error::input("laws.bars", "given", "no [[bars]] table places any bar")),
            (None, true) => None,
        };

        let rmin = model.elements.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let mut laws: Vec<Box<dyn Interaction>> = Vec::new();
        if let Some(es) = &self.laws.element_springs {
            if es.enabled {
                if let Some(kn) = es.kn {
                    positive("laws.element_springs.kn".into(), kn)?;
                }
                if !(es.shear_ratio >= 0.0 && es.shear_ratio.is_finite()) {
                    return Err(Error::input("laws.element_springs.shear_ratio", es.shear_ratio, "must be >= 0"));
                }
                let skin = positive("laws.element_springs.skin".into(), es.skin.unwrap_or(0.5 * rmin))?;
                let law = ElementSprings::new(&model, ElementSpringParams { normal_stiffness: es.kn, shear_ratio: es.shear_ratio, skin });
                laws.push(Box::new(if es.linked_pairs == LinkedPairs::Skip { law.skipping_linked_pairs() } else { law }));
            }
        }
        if let Some(ew) = wave_law {
            if !(ew.hourglass >= 0.0 && ew.hourglass.is_finite()) {
                return Err(Error::input("laws.elastic_wave.hourglass", ew.hourglass, "must be a finite number >= 0"));
            }
            if !(ew.rotation_tie >= 0.0 && ew.rotation_tie.is_finite()) {
                return Err(Error::input("laws.elastic_wave.rotation_tie", ew.rotation_tie, "must be a finite number >= 0 (μ_c / μ)"));
            }
            if model.links.is_empty() {
                return Err(Error::input("laws.elastic_wave", "no links", "the elastic-wave law acts on links: add a [links] table (gap_tolerance) that links the elements"));
            }
            let regions = wave_scope.flatten();
            let criterion = match ew.criterion {
                CriterionSpec::Principal => FailureCriterion::Principal,
                CriterionSpec::Stress => FailureCriterion::Stress,
                CriterionSpec::Strain => FailureCriterion::Strain,
            };
            let breakage = breakage("laws.elastic_wave", ew.breakage, ew.fracture_energy)?;
            let shear_fracture_energy = match (ew.shear_fracture_energy, breakage) {
                (None, _) => None,
                (Some(g), Breakage::Softening { .. }) => Some(positive("laws.elastic_wave.shear_fracture_energy".into(), g)?),
                (Some(g), _) => return Err(Error::input("laws.elastic_wave.shear_fracture_energy", g, "only used with breakage = \"softening\"")),
            };
            if breakage != Breakage::None {
                need_strengths(&model, &linked_materials(&model, &regions), "laws.elastic_wave", "elastic-wave links")?;
            }
            let params = ElasticWaveParams {
                gradient: ew.gradient,
                force: ew.force,
                modulus: ew.modulus,
                hourglass: ew.hourglass,
                corotational: ew.corotational,
                normalise: true,
                breakage,
                shear_fracture_energy,
                criterion,
                regions,
                rotation_tie: ew.rotation_tie,
            };
            laws.push(Box::new(ElasticWave::new(&model, params)));
        }
        if let Some(ps) = pore_springs {
            laws.push(Box::new(PoreSprings::new(&model, pore_spring_params(ps, &model, pore_scope.flatten())?)));
        }
        if let Some(it) = &self.laws.interface {
            let at = "laws.interface";
            if !(it.stiffness > 0.0 && it.stiffness.is_finite()) {
                return Err(Error::input(format!("{at}.stiffness"), it.stiffness, "must be a finite number > 0 (α of k_n = α M w l / d)"));
            }
            for (key, value) in [("tensile_strength", it.tensile_strength), ("cohesion", it.cohesion)] {
                if let Some(v) = value.filter(|v| !(*v >= 0.0 && v.is_finite())) {
                    return Err(Error::input(format!("{at}.{key}"), v, "must be a finite number >= 0 (Pa)"));
                }
            }
            if let Some(phi) = it.friction_angle.filter(|p| !(*p >= 0.0 && *p < 90.0)) {
                return Err(Error::input(format!("{at}.friction_angle"), phi, "must be in [0, 90) degrees"));
            }
            let e = &model.elements;
            if !model.links.pairs.iter().any(|&[i, j]| crate::laws::interface::crosses(&between, e.region[i as usize], e.region[j as usize])) {
                return Err(Error::input(format!("{at}.between"), format!("{:?}", it.between), "no link joins these regions: raise links.gap_tolerance or move the elements together"));
            }
            let params = InterfaceParams {
                between,
                stiffness: it.stiffness,
                tensile_strength: it.tensile_strength,
                cohesion: it.cohesion,
                friction_angle: it.friction_angle,
                breakage: breakage(at, it.breakage, it.fracture_energy)?,
            };
            laws.push(Box::new(interface(&model, &params)));
        }
        match (&self.laws.reinforcement, bars.is_empty()) {
            (Some(r), false) => {
                let steel = BarSteel { youngs_modulus: r.e, yield_stress: r.yield_stress, hardening: r.hardening, rupture_strain: r.rupture_strain };
                steel.validate().map_err(|m| keyed_error("laws.reinforcement", "E", &m))?;
                in_range("laws.reinforcement.E".into(), r.e, MODULUS_RANGE, "Pa")?;
                laws.push(Box::new(Reinforcement::new(&model, steel, bars)));
            }
            (None, false) => return Err(Error::input("laws.reinforcement", "(missing)", "members with bar_area need the bars' steel in [laws.reinforcement]")),
            (Some(_), true) => return Err(Error::input("laws.reinforcement", "given", "no [[member]] has a bar_area: there are no bars")),
            (None, true) => {}
        }
        if let Some((law, bars)) = embedded {
            let steel = BarSteel { youngs_modulus: law.e, yield_stress: law.yield_stress, hardening: law.hardening, rupture_strain: law.rupture_strain };
            steel.validate().map_err(|m| keyed_error("laws.bars", "E", &m))?;
            in_range("laws.bars.E".into(), law.e, MODULUS_RANGE, "Pa")?;
            positive("laws.bars.gauge_length".into(), law.gauge_length)?;
            in_range("laws.bars.density".into(), positive("laws.bars.density".into(), law.density)?, DENSITY_RANGE, "kg/m³")?;
            // The bond of the concrete the first bar sits in: its f_c gives the Model Code defaults.
            let host = bars.first().map(|b| b.hosts[0].0[0] as usize).unwrap_or(0);
            let bond = bond_law(&law.bond, model.material_of(host).crushing.map(|c| c.strength))?;
            laws.push(Box::new(EmbeddedBars::new(&model, steel, bond, law.gauge_length, &bars)));
        }
        if laws.is_empty() {
            return Err(Error::input("laws", "none enabled", "enable at least one interaction law (laws.element_springs, laws.elastic_wave, laws.pore_springs)"));
        }

        let group_names: Vec<String> = model.groups.names.clone();
        let group_refs: Vec<&str> = group_names.iter().map(|s| s.as_str()).collect();
        let mut conditions = Vec::new();
        for (k, b) in self.bc.iter().enumerate() {
            let at = format!("bc[{k}]");
            let g = lookup(format!("{at}.group"), &b.group, &group_refs)?;
            let mut dofs = 0u8;
            for d in &b.dofs {
                dofs |= match d.as_str() {
                    "x" => dof::X,
                    "z" => dof::Z,
                    "rot" => dof::ROT,
                    other => return Err(Error::input(format!("{at}.dofs"), other, "each dof is one of \"x\", \"z\", \"rot\"")),
                };
            }
            if dofs == 0 {
                return Err(Error::input(format!("{at}.dofs"), "[]", "name at least one dof"));
            }
            conditions.push(BoundaryCondition { group: b.group.clone(), elements: model.groups.members[g].clone(), dofs, prescription: prescription(&at, b)? });
        }

        let gravity = spec.gravity;
        let mut sim = Simulation::new(model, laws, conditions, gravity, 1.0)?;
        let critical = sim.critical_step();
        if !(self.time.safety > 0.0 && self.time.safety <= 1.0) {
            return Err(Error::input("time.safety", self.time.safety, "must be in (0, 1]"));
        }
        sim.dt = match self.time.dt {
            Some(dt) => {
                positive("time.dt".into(), dt)?;
                if dt > critical.dt_critical {
                    return Err(Error::input("time.dt", dt, format!("above the critical step {:.4e} s (2/ω_max); the run would be unstable", critical.dt_critical)));
                }
                dt
            }
            None => {
                if !critical.dt_critical.is_finite() {
                    return Err(Error::input("time.dt", "(missing)", "no spring in the model bounds the step; give time.dt"));
                }
                self.time.safety * critical.dt_critical
            }
        };
        if !step_advances(sim.dt, critical.dt_critical) {
            let field = if self.time.dt.is_some() { "time.dt" } else { "time.safety" };
            let value = self.time.dt.unwrap_or(self.time.safety);
            return Err(Error::input(field, value, format!("gives a step dt = {:e} s, too small to advance the run (critical step {:.4e} s)", sim.dt, critical.dt_critical)));
        }

        let mut loads = Vec::new();
        for (k, l) in self.load.iter().enumerate() {
            let at = format!("load[{k}]");
            let g = lookup(format!("{at}.group"), &l.group, &group_refs)?;
            let function = match (l.value, &l.sine, &l.table) {
                (None, None, None) => TimeFunction::Constant(1.0),
                (Some(v), None, None) => TimeFunction::Constant(v),
                (None, Some(s), None) => TimeFunction::Sine { amplitude: s.amplitude, frequency: s.frequency, phase: s.phase },
                (None, None, Some(t)) => TimeFunction::Table { time: t.time.clone(), value: t.value.clone() },
                _ => return Err(Error::input(format!("{at}.value"), "several given", "give at most one of value, sine, table (the multiplier of force)")),
            };
            loads.push(Load::new(&sim.model, &at, &l.group, sim.model.groups.members[g].clone(), l.force, function)?);
        }
        sim.set_loads(loads);
        let mut boundaries = Vec::new();
        for (k, a) in self.absorbing.iter().enumerate() {
            let at = format!("absorbing[{k}]");
            let g = lookup(format!("{at}.group"), &a.group, &group_refs)?;
            let axis = match a.normal.as_str() {
                "-z" | "+z" => 1,
                "-x" | "+x" => 0,
                other => return Err(Error::input(format!("{at}.normal"), other, "one of \"-z\", \"+z\", \"-x\", \"+x\" (edges along x or z)")),
            };
            let factor = match a.input_kind {
                InputKind::Outcrop => 1.0,
                InputKind::Incident => 2.0,
            };
            let table = |t: &Option<TableSpec>| {
                t.as_ref().map(|t| TimeFunction::Table { time: t.time.clone(), value: t.value.iter().map(|v| factor * v).collect() })
            };
            let elements = sim.model.groups.members[g].clone();
            // A dashpot acts only on free dofs; the edge must be free at least along its normal or along it.
            let both = dof::X | dof::Z;
            if let Some(&i) = elements.iter().find(|&&i| sim.model.elements.prescribed[i as usize] & both == both) {
                return Err(Error::input(format!("{at}.group"), &a.group, format!("element {i} has both x and z prescribed; an absorbing edge needs a free dof")));
            }
            let names: Vec<&str> = self.material.iter().map(|m| m.name.as_str()).collect();
            let half_space = a.material.as_ref().map(|m| lookup(format!("{at}.material"), m, &names).map(|k| k as u32)).transpose()?;
            boundaries.push(AbsorbingBoundary::lysmer_on(&sim.model, &a.group, elements, axis, [table(&a.input_x), table(&a.input_z)], half_space)?);
        }
        sim.set_absorbing(boundaries);
        let mut ties = Vec::new();
        for (k, t) in self.tie.iter().enumerate() {
            let at = format!("tie[{k}]");
            let by_height = |name: &str, field: &str| -> Result<Vec<u32>> {
                let g = lookup(format!("{at}.{field}"), name, &group_refs)?;
                let mut m = sim.model.groups.members[g].clone();
                m.sort_by(|&p, &q| sim.model.elements.reference[p as usize][1].total_cmp(&sim.model.elements.reference[q as usize][1]));
                Ok(m)
            };
            let (a, b) = (by_height(&t.a, "a")?, by_height(&t.b, "b")?);
            if a.len() != b.len() {
                return Err(Error::input(format!("{at}.b"), &t.b, format!("has {} elements, group {} has {}; tied groups pair element by element", b.len(), t.a, a.len())));
            }
            ties.extend(a.into_iter().zip(b).map(|(p, q)| [p, q]));
        }
        sim.set_ties(ties)?;
        let mut sides = Vec::new();
        for (k, f) in self.free_field.iter().enumerate() {
            let at = format!("free_field[{k}]");
            let g = lookup(format!("{at}.group"), &f.group, &group_refs)?;
            let normal = match f.normal.as_str() {
                "-x" => -1.0,
                "+x" => 1.0,
                other => return Err(Error::input(format!("{at}.normal"), other, "one of \"-x\", \"+x\" (free-field columns stand beside lateral sides)")),
            };
            let m = &sim.model;
            sides.push(FreeFieldBoundary::new(m, &sim.conditions, &sim.absorbing, &at, &f.group, &m.groups.members[g], normal)?);
        }
        sim.set_free_field(sides);

        if self.stage.is_empty() {
            return Err(Error::input("stage", "[]", "define at least one [[stage]]"));
        }
        unique("stage", self.stage.iter().map(|s| s.name.as_str()))?;
        let wall_names: Vec<&str> = self.wall.iter().map(|w| w.name.as_str()).collect();
        let mut stages = Vec::new();
        for s in &self.stage {
            let at = format!("stage[{}]", s.name);
            let steps = match (s.duration, s.steps) {
                (Some(d), None) => {
                    let n = (positive(format!("{at}.duration"), d)? / sim.dt).ceil();
                    if n > MAX_STEPS as f64 {
                        return Err(Error::input(format!("{at}.duration"), d, format!("is {n:.3e} steps of dt = {:.4e} s; at most {MAX_STEPS:e} steps in a run", sim.dt)));
                    }
                    n as u64
                }
                (None, Some(n)) if n > MAX_STEPS => return Err(Error::input(format!("{at}.steps"), n, format!("at most {MAX_STEPS:e} steps in a run"))),
                (None, Some(n)) if n > 0 => n,
                (None, Some(n)) => return Err(Error::input(format!("{at}.steps"), n, "must be > 0")),
                _ => return Err(Error::input(format!("{at}.duration"), "(missing)", "give exactly one of duration or steps")),
            };
            let so_far: u64 = stages.iter().map(|s: &Stage| s.steps).sum();
            if so_far + steps > MAX_STEPS {
                return Err(Error::input(format!("{at}.duration"), s.duration.map_or(steps as f64, |d| d), format!("the stages add up to {} steps; at most {MAX_STEPS:e} steps in a run", so_far + steps)));
            }
            if !(s.mass_damping >= 0.0 && s.mass_damping.is_finite()) {
                return Err(Error::input(format!("{at}.mass_damping"), s.mass_damping, "must be >= 0 (1/s)"));
            }
            let damping = match &s.rayleigh {
                Some(_) if s.mass_damping > 0.0 => return Err(Error::input(format!("{at}.rayleigh"), "with mass_damping", "give either rayleigh or mass_damping")),
                Some(r) => Damping { local: s.local_damping, ..rayleigh(&format!("{at}.rayleigh"), r)? },
                None => Damping { mass_proportional: s.mass_damping, local: s.local_damping, stiffness_proportional: 0.0 },
            };
            let damping_field = self.damping_field(&at, s, &damping, &mut sim, &group_refs)?;
            // Stiffness damping lowers the critical step: check dt against the damped limit.
            let omega = 2.0 / critical.dt_critical;
            let (rate, what) = match &damping_field {
                Some(f) if f.any_stiffness() => (sim.damping_rate(f), format!("{at}.region_damping")),
                _ => (damping.stiffness_proportional * omega * omega, format!("{at}.rayleigh")),
            };
            let limit = crate::simulation::damped_critical_step(omega, rate);
            if rate > 0.0 && sim.dt > limit {
                return Err(Error::input(
                    what,
                    format!("largest damping rate {rate:.3e} 1/s"),
                    format!("stiffness damping lowers the critical step to {limit:.4e} s, below dt = {:.4e} s; lower time.safety or time.dt", sim.dt),
                ));
            }
            // Stiffness damping on a free-field side's own elements feeds a vertical motion there
            // that grows fivefold every 100 steps whatever dt (with gravity; the cause is not yet
            // found, docs/case-format.md "Damping"); kept off the sides it is stable.
            // As Simulation::evaluate takes β: per element from a field with any, else the stage's.
            let field = damping_field.as_ref().filter(|f| f.any_stiffness());
            let damped = |i: u32| field.map_or(damping.stiffness_proportional > 0.0, |f| f.sqrt_beta[i as usize] > 0.0);
            if let Some(side) = sim.free_field.iter().find(|f| f.elements.iter().any(|&i| damped(i))) {
                let what = if field.is_some() { format!("{at}.region_damping") } else { format!("{at}.rayleigh") };
                return Err(Error::input(
                    what,
                    format!("stiffness damping on free-field side {}", side.group),
                    "is unstable on a free-field side's elements (a known defect): keep it off them, e.g. region_damping with rayleigh on a group inside the sides and mass_damping for the rest",
                ));
            }
            if let Some(u) = s.until_unbalanced {
                if !(u > 0.0 && u < 1.0) {
                    return Err(Error::input(format!("{at}.until_unbalanced"), u, "must be in (0, 1)"));
                }
            }
            if !(0.0..1.0).contains(&s.local_damping) {
                return Err(Error::input(format!("{at}.local_damping"), s.local_damping, "must be in [0, 1)"));
            }
            if let Some(ws) = &s.walls {
                for w in ws {
                    lookup(format!("{at}.walls"), w, &wall_names)?;
                }
            }
            if let Some(r) = s.gravity_ramp {
                positive(format!("{at}.gravity_ramp"), r)?;
                if !s.gravity {
                    return Err(Error::input(format!("{at}.gravity_ramp"), r, "needs gravity = true in the stage"));
                }
            }
            stages.push(Stage {
                name: s.name.clone(),
                steps,
                damping,
                gravity: s.gravity,
                walls: s.walls.clone(),
                until_unbalanced: s.until_unbalanced,
                gravity_ramp: s.gravity_ramp,
                breakage: s.breakage,
                damping_field,
            });
        }

        unique("sensor", self.sensor.iter().map(|s| s.name.as_str()))?;
        let mut sensors = Vec::new();
        for s in &self.sensor {
            let at = format!("sensor[{}]", s.name);
            let (elements, weights) = match (&s.group, s.point) {
                (Some(g), None) => {
                    let members = sim.model.groups.members[lookup(format!("{at}.group"), g, &group_refs)?].clone();
                    let w = vec![1.0 / members.len() as f64; members.len()];
                    (members, w)
                }
                (None, Some(p)) => {
                    finite_all(&format!("{at}.point"), &p)?;
                    // Far from every element the inverse-distance weights are 0/0: an all-NaN history.
                    let [lo, hi] = model_extent(&sim.model.elements);
                    if !(lo[0] <= p[0] && p[0] <= hi[0] && lo[1] <= p[1] && p[1] <= hi[1]) {
                        let extent = format!("[{:.4}, {:.4}] × [{:.4}, {:.4}] m", lo[0], hi[0], lo[1], hi[1]);
                        return Err(Error::input(format!("{at}.point"), format!("{p:?}"), format!("outside the model: the point must lie in {extent} (the elements' extent, one largest radius around it)")));
                    }
                    point_weights(&sim.model.elements, p)
                }
                _ => return Err(Error::input(format!("{at}.group"), "(missing)", "give exactly one of group or point")),
            };
            let e = &sim.model.elements;
            let reference = elements.iter().zip(&weights).fold([0.0; 2], |acc, (&i, &w)| [acc[0] + w * e.reference[i as usize][0], acc[1] + w * e.reference[i as usize][1]]);
            sensors.push(Sensor { name: s.name.clone(), elements, weights, reference, drift_below: s.drift_below.clone() });
        }

        for s in &sensors {
            if let Some(below) = &s.drift_below {
                let names: Vec<&str> = sensors.iter().map(|x| x.name.as_str()).collect();
                let k = lookup(format!("sensor[{}].drift_below", s.name), below, &names)?;
                if !(s.reference[1] > sensors[k].reference[1]) {
                    return Err(Error::input(format!("sensor[{}].drift_below", s.name), below, "must name a sensor lower than this one (drift = Δu_x / Δz)"));
                }
            }
        }
        let total_steps: u64 = stages.iter().map(|s| s.steps).sum();
        let every = |interval: Option<f64>, field: &str, default_count: u64| -> Result<u64> {
            match interval {
                // A subnormal interval is no time at all (and 1/t overflows); below dt it means every step.
            Some(t) if t > 0.0 && t < f64::MIN_POSITIVE => Err(Error::input(field, t, "a subnormal number: give an interval of at least dt (one row or frame a step)")),
            Some(t) => Ok(((positive(field.into(), t)? / sim.dt).round() as u64).max(1)),
                None => Ok((total_steps / default_count).max(1)),
            }
        };
        let frame_every = every(self.output.frame_interval, "output.frame_interval", 50)?;
        let history_every = every(self.output.history_interval, "output.history_interval", 2000)?;
        let region_names = self.region.iter().map(|r| &r.name).chain(self.member.iter().map(|m| &m.name)).chain(self.bars.iter().map(|b| &b.name)).cloned().collect();
        Ok(Prepared {
            title: self.title.clone(),
            sim,
            stages,
            sensors,
            critical,
            vtk: self.output.vtk,
            frame_every,
            history_every,
            gravity,
            regions,
            region_names,
            motions: self.motions.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) const GOOD: &str = r#"
title = "two layers"
[[material]]
name = "sand"
E = 1e7
nu = 0.3
rho = 2000
friction_angle = 30
[[region]]
name = "block"
material = "sand"
packing = "hexagonal"
rectangle = [0, 0, 1, 0.5]
radius = 0.05
[[wall]]
name = "floor"
from = [-1, 0]
to = [2, 0]
material = "sand"
[[group]]
name = "bottom"
region = "block"
box = [-1, -1, 2, 0.06]
[[bc]]
group = "bottom"
kind = "fixed"
[[stage]]
name = "settle"
duration = 0.01
"#;

    #[test]
    fn a_good_case_builds() {
        let p = CaseFile::from_toml(GOOD).unwrap().prepare().unwrap();
        assert_eq!(p.sim.model.elements.len(), 10 * 5 - 2);
        assert!(p.sim.dt > 0.0 && p.sim.dt < p.critical.dt_critical);
        let total: f64 = p.sim.model.elements.area.iter().sum();
        assert!((total - 0.5).abs() < 1e-9, "cell areas sum to the region area, got {total}");
    }

    pub(super) fn error_of(text: &str) -> String {
        match CaseFile::from_toml(text).and_then(|c| c.prepare().map(|_| ())) {
            Err(e) => e.to_string(),
            Ok(()) => panic!("expected an error for\n{text}"),
        }
    }

    #[test]
    fn elastic_wave_combines_with_element_springs_and_checks_its_keys() {
        let text = GOOD.replace("[[stage]]", "[links]\ngap_tolerance = 0.01\n[laws.element_springs]\n[laws.elastic_wave]\nforce = \"paper\"\nhourglass = 0.2\n[[stage]]");
        let p = CaseFile::from_toml(&text).unwrap().prepare().unwrap();
        let names: Vec<&str> = p.sim.laws.iter().map(|l| l.name()).collect();
        assert_eq!(names, ["element_springs", "elastic_wave"]);
        assert!(p.sim.element_fields().iter().any(|(n, _)| n == "stress_xx"));
        let msg = error_of(&text.replace("force = \"paper\"", "force = \"papr\""));
        assert!(msg.starts_with("laws.elastic_wave.force") && msg.contains("did you mean `paper`"), "{msg}");
        let msg = error_of(&text.replace("hourglass = 0.2", "hourglass = -1"));
        assert!(msg.starts_with("laws.elastic_wave.hourglass"), "{msg}");
        let msg = error_of(&text.replace("[links]\ngap_tolerance = 0.01\n", ""));
        assert!(msg.starts_with("laws.elastic_wave"), "{msg}");
        // Breakage: softening needs G_f, G_f needs softening, breakable links need strengths.
        let msg = error_of(&text.replace("hourglass = 0.2", "breakage = \"softening\""));
        assert!(msg.starts_with("laws.elastic_wave.fracture_energy") && msg.contains("needs the fracture energy"), "{msg}");
        let msg = error_of(&text.replace("hourglass = 0.2", "breakage = \"brittle\"\nfracture_energy = 50"));
        assert!(msg.starts_with("laws.elastic_wave.fracture_energy") && msg.contains("only used"), "{msg}");
        let msg = error_of(&text.replace("hourglass = 0.2", "breakage = \"softening\"\nfracture_energy = 50"));
        assert!(msg.starts_with("material[sand].tensile_strength"), "{msg}");
        let strong = text.replace("friction_angle = 30\n", "friction_angle = 30\ntensile_strength = 1e4\ncohesion = 2e4\n");
        CaseFile::from_toml(&strong.replace("hourglass = 0.2", "breakage = \"softening\"\nfracture_energy = 50")).unwrap().prepare().unwrap();
        // G_II: positive, and only with softening.
        CaseFile::from_toml(&strong.replace("hourglass = 0.2", "breakage = \"softening\"\nfracture_energy = 50\nshear_fracture_energy = 200")).unwrap().prepare().unwrap();
        let msg = error_of(&strong.replace("hourglass = 0.2", "breakage = \"softening\"\nfracture_energy = 50\nshear_fracture_energy = -1"));
        assert!(msg.starts_with("laws.elastic_wave.shear_fracture_energy = -1") && msg.contains("> 0"), "{msg}");
        let msg = error_of(&strong.replace("hourglass = 0.2", "breakage = \"brittle\"\nshear_fracture_energy = 200"));
        assert!(msg.starts_with("laws.elastic_wave.shear_fracture_energy") && msg.contains("only used"), "{msg}");
    }

    #[test]
    fn names_that_would_leave_the_output_folder_or_break_a_line_are_refused_before_building() {
        let sensor = |name: &str| GOOD.replace("[[stage]]", &format!("[[sensor]]\nname = {}\ngroup = \"bottom\"\n[[stage]]", serde_json::to_string(name).unwrap()));
        for (name, rule) in [
            ("x/../../escaped", "must not contain / or \\"),
            ("a\\b", "must not contain / or \\"),
            ("..", "must not contain `..`"),
            ("a\u{0}b", "control"),
            ("a\nb", "control"),
            ("a\u{2028}b", "line-separator"),
            (&"s".repeat(101), "longer than 100 bytes"),
        ] {
            let msg = error_of(&sensor(name));
            assert!(msg.starts_with("sensor[0].name = \"") && msg.contains(rule) && !msg.contains('\n'), "{name:?}: {msg}");
        }
        CaseFile::from_toml(&sensor(&"s".repeat(100))).unwrap().prepare().unwrap();
        // Group and region names too; a material's may hold a slash, not a control character.
        assert!(error_of(&GOOD.replace("name = \"bottom\"", "name = \"../b\"")).starts_with("group[0].name = \"../b\""));
        assert!(error_of(&GOOD.replace("name = \"block\"", "name = \"a/b\"")).starts_with("region[0].name"));
        let material = GOOD.replace("name = \"sand\"", "name = \"C30/37\"").replace("material = \"sand\"", "material = \"C30/37\"");
        CaseFile::from_toml(&material).unwrap().prepare().unwrap();
        assert!(error_of(&GOOD.replace("name = \"settle\"", "name = \"a\\u0085b\"")).starts_with("stage[0].name = \"a\\x85b\": must not contain NUL"));
    }

    #[test]
    fn moduli_densities_intervals_and_sensor_points_outside_their_ranges_are_refused() {
        for (from, to, expected) in [
            ("E = 1e7", "E = 1e308", "material[sand].E = 1e308: outside the documented range [1e-6, 1e14] Pa"),
            ("E = 1e7", "E = 1e-300", "material[sand].E = 1e-300: outside"),
            ("rho = 2000", "rho = 1e308", "material[sand].rho = 1e308: outside the documented range [1e-6, 1e8] kg/m³"),
            ("rho = 2000", "rho = 1e-300", "material[sand].rho = 1e-300: outside"),
            ("[[stage]]", "[output]\nframe_interval = 1e-320\n[[stage]]", "output.frame_interval = 1e-320: a subnormal number"),
            ("[[stage]]", "[output]\nhistory_interval = 5e-324\n[[stage]]", "output.history_interval = 5e-324: a subnormal number"),
            ("[[stage]]", "[[sensor]]\nname = \"far\"\npoint = [0.5, 1e308]\n[[stage]]", "sensor[far].point = [0.5, 1e308]: outside the model: the point must lie in [-0.0500, 1.0500] × [-0.0500, 0.4964] m"),
            ("[[stage]]", "[[sensor]]\nname = \"far\"\npoint = [1.2, 0.2]\n[[stage]]", "sensor[far].point = [1.2, 0.2]: outside the model"),
        ] {
            let msg = error_of(&GOOD.replace(from, to));
            assert!(msg.starts_with(expected), "{msg}");
        }
        for (from, to) in [("E = 1e7", "E = 1e14"), ("rho = 2000", "rho = 1e-6"), ("[[stage]]", "[[sensor]]\nname = \"edge\"\npoint = [1.04, 0.49]\n[[stage]]")] {
            CaseFile::from_toml(&GOOD.replace(from, to)).unwrap().prepare().unwrap();
        }
        // Below dt an interval is one row a step, as before.
        let p = CaseFile::from_toml(&GOOD.replace("[[stage]]", "[output]\nhistory_interval = 1e-9\n[[stage]]")).unwrap().prepare().unwrap();
        assert_eq!(p.history_every, 1);
    }

    #[test]
    fn misspelt_key_gets_a_suggestion() {
        let msg = error_of(&GOOD.replace("friction_angle", "frction_angle"));
        assert!(msg.contains("frction_angle") && msg.contains("did you mean `friction_angle`"), "{msg}");
        assert!(msg.starts_with("material[0]"), "{msg}");
    }

    #[test]
    fn bad_values_name_the_field() {
        for (from, to, field) in [
            ("nu = 0.3", "nu = 0.5", "material[sand].nu"),
            ("E = 1e7", "E = -1e7", "material[sand].E"),
            ("radius = 0.05", "radius = -0.05", "region[block].radius"),
            ("kind = \"fixed\"", "kind = \"fixd\"", "bc[0].kind"),
            ("duration = 0.01", "duration = 0.01\ndt = 1.0", "time.dt"),
            ("box = [-1, -1, 2, 0.06]", "box = [5, 5, 6, 6]", "group[bottom]"),
        ] {
            let text = if field == "time.dt" { GOOD.replace(from, from).replace("[[stage]]", "[time]\ndt = 1.0\n[[stage]]") } else { GOOD.replace(from, to) };
            let msg = error_of(&text);
            assert!(msg.starts_with(field), "{field}: {msg}");
            assert_eq!(msg.lines().count(), 1, "{msg}");
        }
    }

    #[test]
    fn point_sensors_weight_the_nearest_elements_by_inverse_distance() {
        let mut e = crate::model::Elements::default();
        for c in [[0.0, 0.0], [2.0, 0.0], [1.0, 3f64.sqrt()], [5.0, 5.0]] {
            e.push(c, 1.0, 1.0, 0, 0, 1.0, 1.0);
        }
        let (members, w) = point_weights(&e, [1.0, 3f64.sqrt() / 3.0]);
        assert_eq!(members.len(), 3);
        assert!(!members.contains(&3));
        for x in w {
            assert!((x - 1.0 / 3.0).abs() < 1e-12);
        }
        assert_eq!(point_weights(&e, [2.0, 0.0]), (vec![1], vec![1.0]));
    }
}

#[cfg(test)]
mod member_tests {
    use super::*;
    use crate::geom::{norm, sub};

    pub(super) const FRAME: &str = r#"
[model]
plane = "stress"
[[material]]
name = "concrete"
E = 2.5e10
nu = 0.2
rho = 2400
friction_angle = 35
cohesion = 6e6
tensile_strength = 3e6
[[member]]
name = "left"
material = "concrete"
points = [[0, 0], [0, 4.25]]
depth = 0.5
rows = 4
[[member]]
name = "right"
material = "concrete"
points = [[6, 0], [6, 4.25]]
depth = 0.5
rows = 4
[[member]]
name = "beam"
material = "concrete"
points = [[0, 4], [6, 4]]
depth = 0.5
rows = 4
bar_area = 1e-3
[laws.reinforcement]
yield_stress = 4e8
rupture_strain = 0.05
[links]
gap_tolerance = 0.5
[laws.pore_springs]
[[bc]]
group = "left.start"
kind = "fixed"
[[bc]]
group = "right.start_centre"
kind = "fixed"
dofs = ["x", "z"]
[[stage]]
name = "s"
steps = 1
"#;

    #[test]
    fn a_portal_frame_builds_with_joined_members_and_support_groups() {
        let p = CaseFile::from_toml(FRAME).unwrap().prepare().unwrap();
        let m = &p.sim.model;
        let beam = m.groups.get("beam").unwrap();
        assert!(m.groups.get("beam.start").is_none() && m.groups.get("left.end").is_some());
        assert_eq!(m.groups.get("right.start_centre").unwrap().len(), 1);
        // The beam is linked to both columns.
        for column in ["left", "right"] {
            let col = m.groups.get(column).unwrap();
            let joined = m.links.pairs.iter().filter(|[i, j]| (beam.contains(i) && col.contains(j)) || (beam.contains(j) && col.contains(i))).count();
            assert!(joined >= 4, "{column}: {joined} links to the beam");
        }
        assert_eq!(p.sim.laws.iter().map(|l| l.name()).collect::<Vec<_>>(), ["pore_springs", "reinforcement"]);
        let area: f64 = m.elements.area.iter().sum();
        assert!(area > 0.5 * (4.0 + 4.0 + 6.0) * 0.9 && area < 0.5 * (4.0 + 4.0 + 6.0) * 1.05, "area {area}");
    }

    /// The frame in plane strain on a soil region whose ν (0.35) pore springs cannot reach.
    fn frame_on_soil(pore_regions: &str) -> String {
        FRAME.replace("plane = \"stress\"", "plane = \"strain\"").replace(
            "[laws.pore_springs]",
            &format!(
                "[[material]]\nname = \"clay\"\nE = 1e8\nnu = 0.35\nrho = 1800\nfriction_angle = 25\n\
                 [[region]]\nname = \"soil\"\nmaterial = \"clay\"\npacking = \"hexagonal\"\nrectangle = [-2, -1.3112, 8, -0.06]\nradius = 0.1\n\
                 [laws.elastic_wave]\nregions = [\"soil\"]\n[laws.element_springs]\nlinked_pairs = \"skip\"\n[laws.pore_springs]\n{pore_regions}"
            ),
        )
    }

    #[test]
    fn a_frame_on_soil_keeps_each_law_to_its_own_links_and_touches_the_soil_by_contact() {
        let p = CaseFile::from_toml(&frame_on_soil("regions = [\"left\", \"right\", \"beam\"]")).unwrap().prepare().unwrap();
        let m = &p.sim.model;
        let soil = m.groups.get("soil").unwrap();
        let in_soil = |i: &u32| soil.contains(i);
        // The frame's base elements touch the soil's top row (within the gap tolerance), yet no link joins them.
        let e = &m.elements;
        let gap = |i: usize, j: usize| norm(sub(e.reference[i], e.reference[j])) - e.radius[i] - e.radius[j];
        let closest = m.groups.get("left.start").unwrap().iter().flat_map(|&i| soil.iter().map(move |&j| gap(i as usize, j as usize))).fold(f64::MAX, f64::min);
        assert!(closest.abs() < 0.01, "the frame base is {closest} m from the soil");
        assert!(m.links.pairs.iter().all(|p| in_soil(&p[0]) == in_soil(&p[1])), "a link joins the frame and the soil");
        let soil_links = m.links.pairs.iter().filter(|p| in_soil(&p[0])).count();
        let frame_links = m.links.len() - soil_links;
        assert!(soil_links > 100 && frame_links > 100, "soil {soil_links}, frame {frame_links} links");
        let names: Vec<&str> = p.sim.laws.iter().map(|l| l.name()).collect();
        assert_eq!(names, ["element_springs", "elastic_wave", "pore_springs", "reinforcement"]);
        // The pore springs draw only the frame's links; the continuum is the soil only.
        let mut lines = crate::laws::LineSet::default();
        p.sim.laws[2].lines(&mut lines);
        assert_eq!(lines.lines.len(), frame_links);
        let continuum = &p.sim.element_fields().into_iter().find(|(n, _)| n == "continuum").unwrap().1;
        assert!((0..m.elements.len()).all(|i| (continuum[i] > 0.5) == in_soil(&(i as u32))));

        // Unscoped pore springs would join the soil too: its ν is out of their reach.
        let msg = CaseFile::from_toml(&frame_on_soil("")).unwrap().prepare().err().unwrap().to_string();
        assert!(msg.starts_with("material[clay].nu"), "{msg}");
        let msg = CaseFile::from_toml(&frame_on_soil("regions = [\"lft\"]")).unwrap().prepare().err().unwrap().to_string();
        assert!(msg.starts_with("laws.pore_springs.regions") && msg.contains("did you mean `left`"), "{msg}");
    }

    /// A 2 m × 0.3 m beam of the elastic-wave law with embedded bars.
    const RC_BEAM: &str = r#"
[model]
plane = "stress"
depth = 0.3
gravity = [0, 0]
[[material]]
name = "concrete"
E = 3e10
nu = 0.2
rho = 2400
compressive_strength = 30e6
[[region]]
name = "beam"
material = "concrete"
packing = "hexagonal"
radius = 0.025
rectangle = [0, 0, 2, 0.3]
[links]
gap_tolerance = 0.01
[laws.element_springs]
linked_pairs = "skip"
[laws.elastic_wave]
[[bars]]
name = "rebar"
region = "beam"
axis = [[0, 0.15], [2, 0.15]]
depth = 0.3
cover = 0.04
longitudinal = { area = 6e-4, diameter = 0.016 }
transverse = { area = 1e-4, diameter = 0.008, spacing = 0.2 }
[laws.bars]
yield_stress = 5e8
rupture_strain = 0.1
[[stage]]
name = "s"
steps = 1
"#;

    #[test]
    fn embedded_bars_get_nodes_hosts_and_groups_and_no_contact() {
        let p = CaseFile::from_toml(RC_BEAM).unwrap().prepare().unwrap();
        let m = &p.sim.model;
        let nodes = m.groups.get("rebar").unwrap();
        assert!(nodes.iter().all(|&i| m.elements.bar_node[i as usize]));
        assert_eq!(m.groups.get("rebar.start").unwrap().len(), 2);
        // Two longitudinal bars at z = 0.04 and 0.26, and ten stirrup layers across.
        let at = |z: f64| nodes.iter().filter(|&&i| (m.elements.reference[i as usize][1] - z).abs() < 1e-9).count();
        assert!(at(0.04) >= 41 && at(0.26) >= 41, "{} {}", at(0.04), at(0.26));
        assert!(m.links.pairs.iter().all(|p| p.iter().all(|&i| !m.elements.bar_node[i as usize])));
        let bars = p.sim.laws.iter().find_map(|l| l.embedded_bars()).unwrap();
        assert_eq!(bars.segment_forces().len(), nodes.len() - 2 - 10);
        // The bars' nodes are lighter than the concrete, but the step stays that of the concrete.
        assert!(p.sim.dt > 0.2 * p.critical.dt_cfl, "dt {} vs CFL {}", p.sim.dt, p.critical.dt_cfl);
    }

    #[test]
    fn bad_bar_input_names_the_field() {
        let error = |from: &str, to: &str| CaseFile::from_toml(&RC_BEAM.replacen(from, to, 1)).unwrap().prepare().err().unwrap().to_string();
        let msg = error("cover = 0.04", "cover = 0.2");
        assert!(msg.starts_with("bars[rebar].cover"), "{msg}");
        let msg = error("spacing = 0.2", "spacing = 0");
        assert!(msg.starts_with("bars[rebar].transverse.spacing"), "{msg}");
        let msg = error("axis = [[0, 0.15], [2, 0.15]]", "axis = [[0, 1.15], [2, 1.15]]");
        assert!(msg.starts_with("bars[rebar].axis") && msg.contains("outside the concrete"), "{msg}");
        let msg = error("region = \"beam\"\naxis", "region = \"bean\"\naxis");
        assert!(msg.starts_with("bars[rebar].region"), "{msg}");
        let msg = error("[laws.bars]\nyield_stress = 5e8\nrupture_strain = 0.1\n", "");
        assert!(msg.starts_with("laws.bars"), "{msg}");
        let msg = error("compressive_strength = 30e6\n", "");
        assert!(msg.starts_with("laws.bars.bond.tau_max"), "{msg}");
        let msg = error("compressive_strength = 30e6\n", "compressive_strength = 30e6\npeak_strain = 1e-4\n");
        assert!(msg.starts_with("material[concrete].peak_strain"), "{msg}");
    }

    #[test]
    fn bad_member_input_names_the_field() {
        let msg = CaseFile::from_toml(&FRAME.replacen("rows = 4", "rows = 1", 1)).unwrap().prepare().err().unwrap().to_string();
        assert!(msg.starts_with("member[left].rows"), "{msg}");
        let msg = CaseFile::from_toml(&FRAME.replacen("points = [[0, 0], [0, 4.25]]", "points = [[0, 0]]", 1)).unwrap().prepare().err().unwrap().to_string();
        assert!(msg.starts_with("member[left].points"), "{msg}");
        let msg = CaseFile::from_toml(&FRAME.replace("rupture_strain = 0.05", "rupture_strain = 0.001")).unwrap().prepare().err().unwrap().to_string();
        assert!(msg.starts_with("laws.reinforcement.rupture_strain"), "{msg}");
        let msg = CaseFile::from_toml(&FRAME.replace("[laws.reinforcement]\nyield_stress = 4e8\nrupture_strain = 0.05\n", "")).unwrap().prepare().err().unwrap().to_string();
        assert!(msg.starts_with("laws.reinforcement"), "{msg}");
    }
}

#[cfg(test)]
mod size_tests {
    use super::member_tests::FRAME;
    use super::tests::{error_of, GOOD};
    use super::*;

    #[test]
    fn models_above_the_size_limit_are_refused_before_building_unless_allowed() {
        // 3.6e6 discs of a lattice: refused by the estimate, naming the radius.
        let msg = error_of(&GOOD.replace("radius = 0.05", "radius = 0.0002"));
        assert!(msg.starts_with("region[block].radius = 0.0002: the model would have about 3.608e6 elements"), "{msg}");
        assert!(msg.contains("more than the 2e6 elements") && msg.contains("allow_large = true") && msg.contains("GiB"), "{msg}");
        // Asked for, the size check lets it through: here to the lattice's own bound of 1e7 discs.
        let big = GOOD.replace("radius = 0.05", "radius = 0.0001");
        assert!(error_of(&big).starts_with("region[block].radius = 0.0001: the model would have about 1.443e7"));
        let msg = error_of(&big.replace("title = \"two layers\"", "title = \"two layers\"\n[model]\nallow_large = true"));
        assert!(msg.contains("more than the 10000000 this generator handles"), "{msg}");
        // A random packing by its mean disc area.
        let random = GOOD.replace("packing = \"hexagonal\"", "packing = \"random\"\nrmin = 0.0001\nrmax = 0.0002\nporosity = 0.2").replace("radius = 0.05\n", "");
        assert!(error_of(&random).starts_with("region[block].rmin = 0.0001: the model would have about 5.457e6"));
        // Members had no bound but their own 1e7 (rows = 1e9 aborted on memory before that one).
        let msg = error_of(&FRAME.replacen("rows = 4", "rows = 1000000000", 1));
        assert!(msg.starts_with("member[left].rows = 1000000000: the model would have about"), "{msg}");
        let msg = error_of(&FRAME.replacen("points = [[0, 0], [0, 4.25]]", "points = [[0, 0], [0, 1e6]]", 1).replacen("rows = 4", "rows = 2", 1));
        assert!(msg.starts_with("member[left].points = 2 points: the model would have about"), "{msg}");
    }

    #[test]
    fn elements_far_apart_are_refused_for_their_contact_grid() {
        // One disc 5,000 km from the block: a grid of 3e8 cells of 0.1 m over the box between them.
        let far = "[[region]]\nname = \"far\"\nmaterial = \"sand\"\npacking = \"explicit\"\nx = [5e6]\nz = [0.25]\nr = [0.05]\n[[wall]]";
        let msg = error_of(&GOOD.replacen("[[wall]]", far, 1));
        assert!(msg.starts_with("region[far].x = [5.0000e6, 2.0000e-1] to [5.0000e6, 3.0000e-1] m: with the rest of the model the bounding box is 5.0000e6 x"), "{msg}");
        assert!(msg.contains("more than the 1e8 cells"), "{msg}");
    }

    #[test]
    fn coordinates_velocities_and_accelerations_outside_their_ranges_are_refused_with_their_field() {
        let velocity = |v: &str| GOOD.replace("kind = \"fixed\"", &format!("kind = \"velocity\"\n{v}"));
        let acceleration = |v: &str| GOOD.replace("kind = \"fixed\"", &format!("kind = \"acceleration\"\n{v}"));
        for (text, expected) in [
            (GOOD.replace("title = \"two layers\"", "[model]\ngravity = [0, 1e30]"), "model.gravity[1] = 1e30: outside the documented range ±1e6 m/s²"),
            (GOOD.replace("rectangle = [0, 0, 1, 0.5]", "rectangle = [0, 0, 1e8, 0.5]"), "region[block].rectangle[2] = 100000000: outside the documented range ±1e7 m"),
            (GOOD.replace("from = [-1, 0]", "from = [-1, 1.8446744073709552e19]"), "wall[floor].from[1] = 18446744073709552000: outside"),
            (GOOD.replace("material = \"sand\"\n[[group]]", "material = \"sand\"\nvelocity = [1e9, 0]\n[[group]]"), "wall[floor].velocity[0] = 1000000000: outside the documented range ±1e5 m/s"),
            (velocity("value = 1e9"), "bc[0].value = 1000000000: outside the documented range ±1e5 m/s"),
            (velocity("table = { time = [0, 1], value = [0, -2e5] }"), "bc[0].table.value[1] = -200000: outside"),
            (acceleration("sine = { amplitude = 1e308, frequency = 1 }"), "bc[0].sine.amplitude = 1e308: outside the documented range ±1e6 m/s²"),
            (GOOD.replace("radius = 0.05", "radius = 1e9"), "region[block].radius = 1000000000: outside the documented range ±1e7 m"),
        ] {
            let msg = error_of(&text);
            assert!(msg.starts_with(expected), "{msg}\nwanted {expected}");
        }
        // At the limits they are accepted.
        for text in [GOOD.replace("title = \"two layers\"", "[model]\ngravity = [0, -1e6]"), velocity("value = 1e5"), acceleration("value = -1e6")] {
            CaseFile::from_toml(&text).unwrap().prepare().unwrap();
        }
    }
}

/// Property tests of the parser (issue 13, item 6): whatever the text, `from_toml` and `prepare`
/// end in `Ok` or an `Error`, never a panic. A fixed seed and case count keep the verdict and the
/// time (a few seconds in `cargo test --release`) the same on every run; a failure found is kept
/// below as an ordinary test (`regressions`), not in a proptest-regressions file.
#[cfg(test)]
mod fuzz_tests {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

    const EXAMPLES: [&str; 4] = [
        include_str!("../../../tests/data/good.toml"),
        include_str!("../../../examples/sweep_small/case.toml"),
        include_str!("../../../examples/notched_beam/case.toml"),
        include_str!("../../../examples/granular_column/case.toml"),
    ];

    /// Values a mutation puts in place of a number: the edges of every range and of f64, and
    /// values of the wrong type or shape.
    const VALUES: [&str; 24] = [
        "1e308", "-1e308", "5e-324", "1e-300", "0", "-0.0", "-1", "nan", "inf", "-inf", "1e30", "18446744073709551616", "9223372036854775807",
        "-9223372036854775808", "\"x\"", "[]", "[1, 2, 3]", "{}", "{ a = 1 }", "true", "[[1e308]]", "1979-05-27", "0.5", "1e7",
    ];

    fn runner(cases: u32) -> TestRunner {
        let config = Config { cases, failure_persistence: None, max_shrink_iters: 256, ..Config::default() };
        TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &[13; 32]))
    }

    /// Parse and build; a panic is the only failure (caught by proptest, shrunk and reported).
    fn outcome(text: &str) -> &'static str {
        match CaseFile::from_toml(text).and_then(|c| c.prepare()) {
            Ok(_) => "ok",
            Err(Error::Input { .. }) => "input error",
            Err(_) => "other error",
        }
    }

    /// One edit of `text`: a number replaced by one of `VALUES`, a line dropped or doubled, a
    /// few characters replaced by arbitrary ones.
    fn edit(text: &str, (kind, at, v, noise): &(u8, prop::sample::Index, usize, String)) -> String {
        let bytes = text.as_bytes();
        let starts: Vec<usize> = (0..bytes.len()).filter(|&i| bytes[i].is_ascii_digit() && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric() && bytes[i - 1] != b'.')).collect();
        let lines: Vec<&str> = text.lines().collect();
        match kind {
            0 if !starts.is_empty() => {
                let s = starts[at.index(starts.len())];
                let end = s + text[s..].find(|c: char| !(c.is_ascii_alphanumeric() || "+-.".contains(c))).unwrap_or(text.len() - s);
                format!("{}{}{}", &text[..s], VALUES[*v], &text[end..])
            }
            1 if !lines.is_empty() => lines.iter().enumerate().filter(|&(k, _)| k != at.index(lines.len())).map(|(_, l)| *l).collect::<Vec<_>>().join("\n"),
            2 if !lines.is_empty() => lines.iter().enumerate().flat_map(|(k, l)| if k == at.index(lines.len()) { vec![*l, *l] } else { vec![*l] }).collect::<Vec<_>>().join("\n"),
            _ => {
                let s = text.char_indices().map(|(i, _)| i).nth(at.index(text.chars().count().max(1))).unwrap_or(0);
                let end = text[s..].char_indices().nth(4).map_or(text.len(), |(i, _)| s + i);
                format!("{}{noise}{}", &text[..s], &text[end..])
            }
        }
    }

    /// An example case with one to three edits.
    fn mutated() -> impl Strategy<Value = String> {
        let one = (0..4u8, any::<prop::sample::Index>(), 0..VALUES.len(), "\\PC{0,12}");
        (0..EXAMPLES.len(), prop::collection::vec(one, 1..=3)).prop_map(|(e, edits)| edits.iter().fold(EXAMPLES[e].to_string(), |t, x| edit(&t, x)))
    }

    /// TOML-shaped text from pieces of the case vocabulary: tables, arrays of tables, keys and
    /// values of every type, in any order.
    fn tomlish() -> impl Strategy<Value = String> {
        let table = prop::sample::select(vec!["model", "material", "region", "member", "wall", "group", "bc", "load", "absorbing", "time", "stage", "sensor", "output", "links", "laws.element_springs", "laws.pore_springs", "laws.elastic_wave", "bars"]);
        let key = prop::sample::select(vec!["name", "material", "packing", "radius", "rectangle", "polygon", "x", "z", "r", "E", "nu", "rho", "points", "depth", "rows", "from", "to", "group", "kind", "value", "duration", "steps", "dt", "safety", "gravity", "point", "rmin", "rmax", "porosity", "sine", "table", "allow_large"]);
        let value = prop_oneof![
            prop::sample::select(VALUES.to_vec()).prop_map(str::to_string),
            any::<f64>().prop_map(|x| format!("{x:?}")),
            any::<i64>().prop_map(|x| x.to_string()),
            "\"[a-z]{0,6}\"".prop_map(|s| s),
            prop::collection::vec(-1e3f64..1e3, 0..5).prop_map(|v| format!("{v:?}")),
        ];
        let line = prop_oneof![
            table.clone().prop_map(|t| format!("[{t}]")),
            table.prop_map(|t| format!("[[{t}]]")),
            (key, value).prop_map(|(k, v)| format!("{k} = {v}")),
        ];
        prop::collection::vec(line, 0..24).prop_map(|l| l.join("\n"))
    }

    /// How many inputs: `default` in `cargo test`, scaled by `EXDEM_FUZZ_EXAMPLES` / 200 in a
    /// longer campaign (the variable `make fuzz` sets for the Hypothesis tests, default 200).
    fn cases(default: u32) -> u32 {
        let scale = std::env::var("EXDEM_FUZZ_EXAMPLES").ok().and_then(|n| n.parse::<f64>().ok()).map_or(1.0, |n| (n / 200.0).max(1.0));
        (default as f64 * scale).min(1e9) as u32
    }

    /// Runs a property over `cases` inputs and tallies the outcomes.
    fn never_panics(strategy: impl Strategy<Value = String>, cases: u32) -> std::collections::BTreeMap<&'static str, usize> {
        let tally = std::cell::RefCell::new(std::collections::BTreeMap::new());
        runner(cases)
            .run(&strategy, |text| {
                *tally.borrow_mut().entry(outcome(&text)).or_insert(0) += 1;
                Ok(())
            })
            .unwrap();
        let tally = tally.into_inner();
        eprintln!("{cases} inputs: {tally:?}");
        tally
    }

    #[test]
    fn arbitrary_text_is_parsed_or_refused_never_a_panic() {
        let tally = never_panics("\\PC{0,200}|[\\[\\]a-z_=\"0-9.,{}\\n -]{0,200}", cases(2048));
        assert_eq!(tally.values().sum::<usize>(), cases(2048) as usize, "{tally:?}");
    }

    #[test]
    fn toml_shaped_text_is_parsed_or_refused_never_a_panic() {
        never_panics(tomlish(), cases(2048));
    }

    #[test]
    fn mutated_example_cases_are_built_or_refused_never_a_panic() {
        let tally = never_panics(mutated(), cases(512));
        // The edits leave many cases valid and break many: both outcomes must occur.
        assert!(tally.get("ok").is_some_and(|&n| n > 5) && tally.get("input error").is_some_and(|&n| n > 5), "{tally:?}");
    }

    /// The corpus: inputs that broke the parser or the set-up before (issue 13's fuzzer: panics in
    /// contact.rs, memory aborts, wrapped step counts), each an edit of tests/data/good.toml, kept
    /// here so that every `cargo test` runs them whatever the generators draw.
    #[test]
    fn regressions() {
        let good = EXAMPLES[0];
        for (from, to) in [
            ("title = \"base\"", "title = \"base\"\n[model]\ngravity = [0, 1e30]"),
            ("radius = 0.025", "radius = 0.025\n[[region]]\nname = \"far\"\nmaterial = \"sand\"\npacking = \"explicit\"\nx = [1e308]\nz = [0]\nr = [0.1]"),
            ("radius = 0.025", "radius = 0.025\n[[region]]\nname = \"far\"\nmaterial = \"sand\"\npacking = \"explicit\"\nx = [18446744073709551616.0]\nz = [0]\nr = [0.1]"),
            ("kind = \"fixed\"", "kind = \"acceleration\"\nsine = { amplitude = 1e308, frequency = 1 }"),
            ("kind = \"fixed\"", "kind = \"velocity\"\nvalue = 1e9"),
            ("radius = 0.025", "radius = 0.025\n[[member]]\nname = \"m\"\nmaterial = \"sand\"\npoints = [[0, 1], [1, 1]]\ndepth = 0.2\nrows = 1000000000"),
            ("duration = 0.01", "steps = 18446744073709551615\n[[stage]]\nname = \"more\"\nsteps = 2"),
            ("duration = 0.01", "duration = 1e308"),
            ("safety = 0.5", "safety = 5e-324"),
            ("bc]]", "bc]]\nx = "),
        ] {
            let text = good.replacen(from, to, 1);
            assert_ne!(text, good, "{from}");
            assert_eq!(outcome(&text), "input error", "{to}");
        }
        let deep = format!("x = {}{}\n{good}", "[".repeat(500), "]".repeat(500));
        assert_eq!(outcome(&deep), "input error");
    }
}
