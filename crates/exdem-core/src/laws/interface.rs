//! Interface: a structure bonded to the soil it stands on. The links between the elements of each
//! listed pair of regions (made by `[links]` where their gap is within the link gap) carry a
//! normal and a shear spring with the link mechanics of the pore springs (corotational, exact
//! −∂W/∂q), until a link fails in tension (f_n > σ_t w l) or in Mohr–Coulomb shear
//! (|f_s| > c w l + tan φ f_c); the pair is then left to the element springs (contact with friction).
//!
//! Stiffness rule: with M = λ + 2μ and G the constrained and shear moduli of the softer material
//! of the pair (the lower E), d its element diameter and w the link's section,
//!   k_n = α M w l / d,   k_s = α G w l / d.
//! A row of soil elements of thickness d under a face w has the normal stiffness M w l / d, so the
//! interface adds 1/α of one soil row's compliance in series (α = 10 by default: a tenth of one
//! row), whatever the element size: it does not soften the foundation.

use super::pore_springs::{LinkSpring, PoreSpringParams, PoreSprings};
use super::Breakage;
use crate::model::Model;

/// Settings of the interface law.
#[derive(Clone, Debug, PartialEq)]
pub struct InterfaceParams {
    /// Region pairs (indices) whose links the interface carries.
    pub between: Vec<[u32; 2]>,
    /// α of the stiffness rule.
    pub stiffness: f64,
    /// Strengths (Pa, Pa, degrees); `None`: the softer material's.
    pub tensile_strength: Option<f64>,
    pub cohesion: Option<f64>,
    pub friction_angle: Option<f64>,
    pub breakage: Breakage,
}

/// Default α of the stiffness rule.
pub const DEFAULT_INTERFACE_STIFFNESS: f64 = 10.0;

/// Whether a link between elements of regions `a` and `b` crosses one of the interfaces.
pub fn crosses(between: &[[u32; 2]], a: u32, b: u32) -> bool {
    between.iter().any(|&[p, q]| (p == a && q == b) || (p == b && q == a))
}

/// The interface law: pore-spring link mechanics on the links across the listed region pairs.
pub fn interface(model: &Model, params: &InterfaceParams) -> PoreSprings {
    let e = &model.elements;
    let carried = model.links.pairs.iter().map(|&[i, j]| crosses(&params.between, e.region[i as usize], e.region[j as usize])).collect();
    let (l, plane, p) = (model.depth, model.plane, params.clone());
    let springs = PoreSpringParams { c1: Vec::new(), c2: Vec::new(), breakage: params.breakage, regions: None };
    PoreSprings::with_springs(model, springs, "interface", carried, move |k, i, j| {
        let soft = if model.material_of(i).youngs_modulus <= model.material_of(j).youngs_modulus { i } else { j };
        let m = model.material_of(soft);
        let (shear, diameter) = (m.shear_modulus(), 2.0 * e.radius[soft]);
        let scale = p.stiffness * model.links.section[k] * l / diameter;
        LinkSpring {
            kn: scale * (m.lame_lambda(plane) + 2.0 * shear),
            kt: scale * shear,
            tensile_strength: p.tensile_strength.unwrap_or(m.tensile_strength),
            cohesion: p.cohesion.unwrap_or(m.cohesion),
            friction: p.friction_angle.unwrap_or(m.friction_angle).to_radians().tan(),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::{Dofs, Interaction};
    use crate::material::test_material;
    use crate::model::{FailureMode, Links};

    /// A stiff disc (region 1) on a soft one (region 0), touching.
    fn pair() -> (Model, InterfaceParams) {
        let soft = test_material();
        let mut stiff = test_material();
        stiff.youngs_modulus *= 100.0;
        let mut m = Model::new(vec![soft, stiff]);
        m.elements.push([0.0, 0.0], 0.5, 1.0, 0, 0, 1000.0, 1.0);
        m.elements.push([0.0, 1.0], 0.5, 1.0, 1, 1, 1000.0, 1.0);
        m.links = Links::build(&m.elements, 0.01);
        let params = InterfaceParams { between: vec![[1, 0]], stiffness: 10.0, tensile_strength: Some(1e3), cohesion: Some(1e3), friction_angle: Some(30.0), breakage: Breakage::Brittle };
        (m, params)
    }

    #[test]
    fn stiffness_follows_the_softer_material_and_the_link_breaks_in_tension() {
        let (mut m, params) = pair();
        let mut law = interface(&m, &params);
        // Open the link by h: force α M w l / d · h on the upper disc, downwards.
        let h = 1e-7;
        m.elements.position[1][1] += h;
        let mut f = Dofs::zeros(2);
        law.add_forces(&m, 1e-4, &mut f);
        let mat = &m.materials[0];
        let w = 1.0 / 3f64.sqrt();
        let kn = 10.0 * (mat.lame_lambda(m.plane) + 2.0 * mat.shear_modulus()) * w / 1.0;
        assert!((f.translation[1][1] + kn * h).abs() < 1e-9 * kn * h, "{:?} vs {}", f.translation[1], kn * h);
        // Past σ_t w l it fails in tension.
        m.elements.position[1][1] += 2e3 * w / kn;
        let mut out = Vec::new();
        law.add_forces(&m, 1e-4, &mut f);
        law.failed_links(&m, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].mode, FailureMode::Tension);
    }

    #[test]
    fn links_within_a_region_are_not_the_interfaces() {
        let (mut m, params) = pair();
        m.elements.region[1] = 0;
        let law = interface(&m, &params);
        assert_eq!(law.max_pair_stiffness(&m), 0.0);
    }
}
