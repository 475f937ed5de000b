//! Materials: elastic constants, density, strength and damping, validated on construction.

use crate::error::{Error, Result};

/// Whether the 2-D model is a slice of an infinitely deep body (plane strain) or a thin plate (plane stress).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Plane {
    Strain,
    Stress,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    pub name: String,
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν (−1 < ν < 0.5).
    pub poisson_ratio: f64,
    /// Density ρ (kg/m³).
    pub density: f64,
    /// Friction angle φ (degrees): contact friction μ = tan φ.
    pub friction_angle: f64,
    /// Cohesion c (Pa).
    pub cohesion: f64,
    /// Tensile strength (Pa).
    pub tensile_strength: f64,
    /// Damping ratio ζ of the contact dashpot (0 ≤ ζ < 1).
    pub damping_ratio: f64,
    /// Crushing in compression (concrete); `None`: elastic in compression.
    pub crushing: Option<Crushing>,
}

/// Concrete in compression: the uniaxial envelope the elastic-wave law applies to each element's
/// compressive principal stresses, and that the fibre section analysis integrates.
///
///   |σ| = E ε                                  for ε ≤ ε_c0 = f_c/E
///   |σ| = f_c                                  for ε_c0 < ε ≤ ε_c1 (plateau to the peak strain)
///   |σ| = max(f_c (ε_u − ε)/(ε_u − ε_c1), r f_c)  beyond, ε_u = ε_c1 + 2 G_c/(f_c h)
///
/// with h the element's size (the crack band √A_i), so that the energy dissipated in the
/// softening branch is G_c per unit area of the crushed band whatever the element size.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Crushing {
    /// f_c (Pa, > 0).
    pub strength: f64,
    /// ε_c1, the strain where softening starts (≥ f_c/E).
    pub peak_strain: f64,
    /// G_c (J/m²) of the softening branch.
    pub fracture_energy: f64,
    /// r: the residual strength as a fraction of f_c (0 ≤ r < 1).
    pub residual: f64,
}

impl Crushing {
    /// Check every rule against Young's modulus `young`; `at` names the material.
    pub fn validate(&self, at: &str, young: f64) -> Result<()> {
        for (name, v) in [("compressive_strength", self.strength), ("crushing_energy", self.fracture_energy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::input(format!("{at}.{name}"), v, "must be a finite number > 0"));
            }
        }
        if !(self.peak_strain.is_finite() && self.peak_strain >= self.strength / young) {
            return Err(Error::input(format!("{at}.peak_strain"), self.peak_strain, format!("must be at least the elastic strain at f_c, f_c/E = {:.3e}", self.strength / young)));
        }
        if !(0.0..1.0).contains(&self.residual) {
            return Err(Error::input(format!("{at}.residual_strength"), self.residual, "the fraction of f_c kept after crushing must be in [0, 1)"));
        }
        Ok(())
    }

    /// The compressive stress magnitude at compressive strain κ ≥ 0 in a band of size `band` (m).
    pub fn envelope(&self, young: f64, band: f64, kappa: f64) -> f64 {
        let fc = self.strength;
        if kappa <= fc / young {
            return young * kappa;
        }
        if kappa <= self.peak_strain {
            return fc;
        }
        let ultimate = self.peak_strain + 2.0 * self.fracture_energy / (fc * band);
        (fc * (ultimate - kappa) / (ultimate - self.peak_strain)).max(self.residual * fc)
    }

    /// 1 − d, the share of its elastic compressive stress an element keeps at the largest
    /// compressive strain κ it has reached (secant unloading: the damage is kept, no plastic strain).
    pub fn retained(&self, young: f64, band: f64, kappa: f64) -> f64 {
        if kappa <= self.strength / young {
            1.0
        } else {
            self.envelope(young, band, kappa) / (young * kappa)
        }
    }
}

impl Material {
    /// Check every rule; `at` names the material in messages, e.g. `material[sand]`.
    pub fn validate(&self, at: &str) -> Result<()> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Error::input(format!("{at}.{name}"), v, "must be a finite number"))
            }
        };
        for (name, v) in [
            ("E", self.youngs_modulus),
            ("nu", self.poisson_ratio),
            ("rho", self.density),
            ("friction_angle", self.friction_angle),
            ("cohesion", self.cohesion),
            ("tensile_strength", self.tensile_strength),
            ("damping_ratio", self.damping_ratio),
        ] {
            finite(name, v)?;
        }
        if self.youngs_modulus <= 0.0 {
            return Err(Error::input(format!("{at}.E"), self.youngs_modulus, "Young's modulus must be > 0"));
        }
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            return Err(Error::input(format!("{at}.nu"), self.poisson_ratio, "Poisson's ratio must satisfy -1 < nu < 0.5"));
        }
        if self.density <= 0.0 {
            return Err(Error::input(format!("{at}.rho"), self.density, "density must be > 0"));
        }
        if !(0.0..90.0).contains(&self.friction_angle) {
            return Err(Error::input(format!("{at}.friction_angle"), self.friction_angle, "friction angle must be in [0, 90) degrees"));
        }
        if self.cohesion < 0.0 {
            return Err(Error::input(format!("{at}.cohesion"), self.cohesion, "cohesion must be >= 0"));
        }
        if self.tensile_strength < 0.0 {
            return Err(Error::input(format!("{at}.tensile_strength"), self.tensile_strength, "tensile strength must be >= 0"));
        }
        if !(0.0..1.0).contains(&self.damping_ratio) {
            return Err(Error::input(format!("{at}.damping_ratio"), self.damping_ratio, "damping ratio must be in [0, 1)"));
        }
        if let Some(c) = &self.crushing {
            c.validate(at, self.youngs_modulus)?;
        }
        Ok(())
    }

    /// Shear modulus G = E / 2(1+ν).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Lamé λ of the 3-D solid, or λ* = 2λμ/(λ+2μ) for plane stress.
    pub fn lame_lambda(&self, plane: Plane) -> f64 {
        let (e, nu) = (self.youngs_modulus, self.poisson_ratio);
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let mu = self.shear_modulus();
        match plane {
            Plane::Strain => lambda,
            Plane::Stress => 2.0 * lambda * mu / (lambda + 2.0 * mu),
        }
    }

    /// P-wave modulus λ+2μ of the 2-D model.
    pub fn p_wave_modulus(&self, plane: Plane) -> f64 {
        self.lame_lambda(plane) + 2.0 * self.shear_modulus()
    }

    /// P-wave speed √((λ+2μ)/ρ) in the 2-D model.
    pub fn p_wave_speed(&self, plane: Plane) -> f64 {
        (self.p_wave_modulus(plane) / self.density).sqrt()
    }

    pub fn friction_coefficient(&self) -> f64 {
        self.friction_angle.to_radians().tan()
    }
}

#[cfg(test)]
pub(crate) fn test_material() -> Material {
    Material {
        name: "m".into(),
        youngs_modulus: 1e8,
        poisson_ratio: 0.25,
        density: 2000.0,
        friction_angle: 30.0,
        cohesion: 0.0,
        tensile_strength: 0.0,
        damping_ratio: 0.0,
        crushing: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_each_bad_value_naming_the_field() {
        let bad: [(&str, fn(&mut Material)); 5] = [
            ("m.E", |m| m.youngs_modulus = -1.0),
            ("m.nu", |m| m.poisson_ratio = 0.5),
            ("m.rho", |m| m.density = 0.0),
            ("m.damping_ratio", |m| m.damping_ratio = 1.0),
            ("m.nu", |m| m.poisson_ratio = f64::NAN),
        ];
        for (field, spoil) in bad {
            let mut m = test_material();
            spoil(&mut m);
            match m.validate("m") {
                Err(Error::Input { field: f, .. }) => assert_eq!(f, field),
                other => panic!("expected error on {field}, got {other:?}"),
            }
        }
        assert!(test_material().validate("m").is_ok());
    }

    #[test]
    fn the_crushing_envelope_rises_holds_and_softens_by_its_energy() {
        let c = Crushing { strength: 30e6, peak_strain: 2e-3, fracture_energy: 20e3, residual: 0.1 };
        let (e, h) = (2.5e10, 0.05);
        assert!((c.envelope(e, h, 1e-3) - 2.5e7).abs() < 1e-6);
        assert_eq!(c.envelope(e, h, 1.5e-3), 30e6);
        // ε_u = 2e-3 + 2·20e3/(30e6·0.05) = 0.028667; halfway down the branch: f_c/2.
        let eu = 2e-3 + 2.0 * 20e3 / (30e6 * h);
        assert!((c.envelope(e, h, 0.5 * (2e-3 + eu)) - 15e6).abs() < 1.0);
        assert_eq!(c.envelope(e, h, eu), 3e6);
        // The energy of the branch above the plateau's end, in the band: ½ f_c (ε_u − ε_c1) h = G_c.
        assert!((0.5 * 30e6 * (eu - 2e-3) * h - 20e3).abs() < 1e-6);
        assert_eq!(c.retained(e, h, 1e-3), 1.0);
        assert!((c.retained(e, h, 2e-3) - 30e6 / (e * 2e-3)).abs() < 1e-12);
        let mut m = test_material();
        m.crushing = Some(Crushing { peak_strain: 1e-3, ..c });
        m.youngs_modulus = e;
        match m.validate("m") {
            Err(Error::Input { field, .. }) => assert_eq!(field, "m.peak_strain"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn plane_stress_lambda_is_reduced() {
        let m = test_material();
        let (l, mu) = (m.lame_lambda(Plane::Strain), m.shear_modulus());
        assert!((m.lame_lambda(Plane::Stress) - 2.0 * l * mu / (l + 2.0 * mu)).abs() < 1e-6);
        // plane stress: lambda* + 2 mu = E / (1 - nu^2)
        assert!((m.p_wave_modulus(Plane::Stress) - 1e8 / (1.0 - 0.0625)).abs() < 1e-3);
    }
}
