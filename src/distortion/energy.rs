//! The per-triangle distortion energies as functions of the signed singular values
//! `s1 >= |s2|` of a triangle's surface-to-UV Jacobian (`s2 < 0` on flipped triangles): one
//! table read by the metrics ([`super::metrics`]), the atlas quality (`atlas::quality`), the
//! atlas builder's stretch bound and the render heat maps.
//!
//! Imports nothing from the crate.

/// A per-triangle distortion measure `f(s1, s2)`; area-weighted means of it are the map's
/// energies. Each variant's doc gives the formula, its value on isometries and the paper.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Energy {
    /// As-rigid-as-possible: `(s1 − 1)² + (s2 − 1)²` = `‖J − R‖²_F` with `R` the closest
    /// rotation (Liu, Zhang, Xu, Gotsman and Gortler 2008); 0 for isometries.
    Arap,
    /// Conformal (LSCM's energy with signed `s2`): `(s1 − s2)² / 2` (Lévy, Petitjean, Ray and
    /// Maillot 2002); 0 for similarities.
    Conformal,
    /// Quasi-conformal distortion `s1 / |s2|`, the ratio of the ellipse's axes (Sander, Snyder,
    /// Gortler and Hoppe 2001); 1 for similarities, infinite for `s2 = 0`.
    QuasiConformal,
    /// MIPS `s1/s2 + s2/s1` (Hormann and Greiner 2000); 2 for similarities. A barrier: finite
    /// only for `s2 > 0`.
    Mips,
    /// Advanced MIPS with `α = 1/2` and exponent scale 1 (Fu, Liu and Guo 2015):
    /// `exp(α·(s1/s2 + s2/s1)/2 + (1 − α)·(s1 s2 + 1/(s1 s2))/2)`; `e` for isometries. A barrier.
    Amips,
    /// Symmetric Dirichlet `s1² + s2² + s1⁻² + s2⁻²` (Smith and Schaefer 2015); 4 for
    /// isometries. A barrier.
    SymmetricDirichlet,
    /// Squared L2 stretch `(1/s1² + 1/s2²) / 2`, the mean squared stretch of the UV-to-surface
    /// map (Sander, Snyder, Gortler and Hoppe 2001); the L2 stretch of a map is the square root
    /// of its area-weighted mean. 1 for isometries.
    L2Stretch,
    /// Area ratio `s1 s2` (`det J`, UV over 3D area); 1 for area-preserving maps. The area
    /// distortion of [`super::Metrics`] is `|ln(s1 s2)|`.
    Area,
}

impl Energy {
    /// Every entry of the table.
    pub const ALL: [Energy; 8] = [
        Energy::Arap,
        Energy::Conformal,
        Energy::QuasiConformal,
        Energy::Mips,
        Energy::Amips,
        Energy::SymmetricDirichlet,
        Energy::L2Stretch,
        Energy::Area,
    ];

    /// The per-triangle value `f(s1, s2)` (formulas on the variants).
    #[inline]
    pub fn of(self, s1: f64, s2: f64) -> f64 {
        match self {
            Energy::Arap => (s1 - 1.0).powi(2) + (s2 - 1.0).powi(2),
            Energy::Conformal => 0.5 * (s1 - s2).powi(2),
            Energy::QuasiConformal => s1 / s2.abs(),
            Energy::Mips => s1 / s2 + s2 / s1,
            Energy::Amips => {
                let j = s1 * s2;
                (0.5 * 0.5 * Energy::Mips.of(s1, s2) + 0.5 * 0.5 * (j + 1.0 / j)).exp()
            }
            Energy::SymmetricDirichlet => s1 * s1 + s2 * s2 + 1.0 / (s1 * s1) + 1.0 / (s2 * s2),
            Energy::L2Stretch => 0.5 * (1.0 / (s1 * s1) + 1.0 / (s2 * s2)),
            Energy::Area => s1 * s2,
        }
    }

    /// The value on an isometry (`s1 = s2 = 1`).
    pub fn at_rest(self) -> f64 {
        self.of(1.0, 1.0)
    }

    /// A barrier: infinite as `s2 → 0⁺` and not defined for flipped triangles (`s2 < 0`), so a
    /// map's mean is reported only when every triangle has `s2 > 0`.
    pub fn is_barrier(self) -> bool {
        matches!(
            self,
            Energy::Mips | Energy::Amips | Energy::SymmetricDirichlet
        )
    }

    /// Snake-case key, as in the JSON reports.
    pub fn key(self) -> &'static str {
        match self {
            Energy::Arap => "arap",
            Energy::Conformal => "conformal",
            Energy::QuasiConformal => "quasi_conformal",
            Energy::Mips => "mips",
            Energy::Amips => "amips",
            Energy::SymmetricDirichlet => "symmetric_dirichlet",
            Energy::L2Stretch => "l2_stretch",
            Energy::Area => "area",
        }
    }

    /// Human-readable name.
    pub fn name(self) -> &'static str {
        match self {
            Energy::Arap => "ARAP",
            Energy::Conformal => "conformal",
            Energy::QuasiConformal => "quasi-conformal",
            Energy::Mips => "MIPS",
            Energy::Amips => "AMIPS",
            Energy::SymmetricDirichlet => "symmetric Dirichlet",
            Energy::L2Stretch => "L2 stretch²",
            Energy::Area => "area ratio",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_at_rest_and_barriers() {
        let rest = [0.0, 0.0, 1.0, 2.0, std::f64::consts::E, 4.0, 1.0, 1.0];
        for (e, want) in Energy::ALL.iter().zip(rest) {
            assert!((e.at_rest() - want).abs() < 1e-15, "{e:?}");
        }
        for e in Energy::ALL {
            let v = e.of(2.0, 0.0);
            let infinite =
                e.is_barrier() || matches!(e, Energy::QuasiConformal | Energy::L2Stretch);
            assert_eq!(!v.is_finite(), infinite, "{e:?}");
        }
        let keys: std::collections::HashSet<_> = Energy::ALL.iter().map(|e| e.key()).collect();
        assert_eq!(keys.len(), Energy::ALL.len());
        // Scale 2: s = (2, 2).
        assert_eq!(Energy::Arap.of(2.0, 2.0), 2.0);
        assert_eq!(Energy::Conformal.of(2.0, 2.0), 0.0);
        assert_eq!(Energy::L2Stretch.of(2.0, 2.0), 0.25);
        assert_eq!(Energy::Area.of(2.0, 2.0), 4.0);
        // A mirror: s = (1, −1).
        assert_eq!(Energy::Arap.of(1.0, -1.0), 4.0);
        assert_eq!(Energy::Conformal.of(1.0, -1.0), 2.0);
        assert_eq!(Energy::QuasiConformal.of(1.0, -1.0), 1.0);
    }
}
