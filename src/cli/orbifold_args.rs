//! `unfold param`'s options of the cone methods (`--method orbifold`, and `bff` on closed meshes):
//! the orbifold, the cones, their placement, the weights and BFF's cone budget, as clap
//! arguments and as the library's [`OrbifoldOptions`].
//!
//! Imports `methods::options` only; only `cli` imports it.

use clap::ValueEnum;

use crate::methods::options::{
    BffBoundary, BffExtension, ConePlacement, Orbifold, OrbifoldOptions, TutteWeights,
};

/// `--method orbifold`'s options.
#[derive(clap::Args, Clone, Debug)]
pub struct OrbifoldArgs {
    /// Orbifold: cone angles {π/2, π, π/2} (442, a square), {2π/3 ×3} (333), {π, 2π/3, π/3}
    /// (632) or {π ×4} (2222).
    #[arg(long, value_enum, default_value_t = OrbifoldArg::O442)]
    pub orbifold: OrbifoldArg,
    /// Cone vertices `I,J,K[,L]` (0-based, in cut-path order); default: placed by
    /// `--cone-placement`.
    #[arg(long, value_delimiter = ',')]
    pub cones: Vec<u32>,
    /// Where cones go when `--cones` is not given: far apart, or at the largest curvature.
    #[arg(long, value_enum, default_value_t = ConePlacementArg::Far)]
    pub cone_placement: ConePlacementArg,
    /// Orbifold weights: mean-value (bijective on any mesh) or cotan (harmonic, symmetric).
    #[arg(long, value_enum, default_value_t = OrbifoldWeightsArg::MeanValue)]
    pub orbifold_weights: OrbifoldWeightsArg,
    /// BFF on a closed mesh: cones placed at most (without `--cones`).
    #[arg(long, default_value_t = 8)]
    pub max_cones: usize,
    /// BFF on a closed mesh: stop placing cones once the area distortion (mean |ln σ1σ2| at the
    /// best scale) is at most this.
    #[arg(long, default_value_t = 0.25)]
    pub area_distortion: f64,
    /// BFF on a disk: keep the boundary lengths, map onto a circle, or onto a polygon with
    /// `--corners` (equal turning angles; four corners: a rectangle).
    #[arg(long, value_enum, default_value_t = BffBoundaryArg::Lengths)]
    pub bff_boundary: BffBoundaryArg,
    /// BFF's polygon corners `I,J,K[,...]` (0-based boundary vertices).
    #[arg(long, value_delimiter = ',')]
    pub corners: Vec<u32>,
    /// BFF on a disk: extend the boundary curve harmonically (the boundary exactly as built),
    /// or `x` harmonically and `y` as its conjugate (as the BFF program does).
    #[arg(long, value_enum, default_value_t = BffExtensionArg::Harmonic)]
    pub bff_extension: BffExtensionArg,
    /// BFF on a disk: shift every Laplacian by this times the identity (the BFF program
    /// regularises with 1e-8; with it and `--bff-extension conjugate` its maps are reproduced).
    #[arg(long, default_value_t = 0.0)]
    pub bff_shift: f64,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum BffExtensionArg {
    #[default]
    Harmonic,
    Conjugate,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum BffBoundaryArg {
    #[default]
    Lengths,
    Circle,
    Polygon,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum OrbifoldArg {
    #[default]
    #[value(name = "442")]
    O442,
    #[value(name = "333")]
    O333,
    #[value(name = "632")]
    O632,
    #[value(name = "2222")]
    O2222,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum ConePlacementArg {
    #[default]
    Far,
    Curvature,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum OrbifoldWeightsArg {
    #[default]
    MeanValue,
    Cotan,
}

impl OrbifoldArgs {
    pub fn options(&self) -> OrbifoldOptions {
        OrbifoldOptions {
            kind: match self.orbifold {
                OrbifoldArg::O442 => Orbifold::O442,
                OrbifoldArg::O333 => Orbifold::O333,
                OrbifoldArg::O632 => Orbifold::O632,
                OrbifoldArg::O2222 => Orbifold::O2222,
            },
            cones: self.cones.clone(),
            placement: match self.cone_placement {
                ConePlacementArg::Far => ConePlacement::Far,
                ConePlacementArg::Curvature => ConePlacement::Curvature,
            },
            weights: match self.orbifold_weights {
                OrbifoldWeightsArg::MeanValue => TutteWeights::MeanValue,
                OrbifoldWeightsArg::Cotan => TutteWeights::Cotan,
            },
            max_cones: self.max_cones,
            area_target: self.area_distortion,
            bff_boundary: match self.bff_boundary {
                BffBoundaryArg::Lengths => BffBoundary::Lengths,
                BffBoundaryArg::Circle => BffBoundary::Circle,
                BffBoundaryArg::Polygon => BffBoundary::Polygon,
            },
            corners: self.corners.clone(),
            bff_extension: match self.bff_extension {
                BffExtensionArg::Harmonic => BffExtension::Harmonic,
                BffExtensionArg::Conjugate => BffExtension::Conjugate,
            },
            bff_shift: self.bff_shift,
        }
    }
}

impl Default for OrbifoldArgs {
    fn default() -> Self {
        let o = OrbifoldOptions::default();
        OrbifoldArgs {
            orbifold: OrbifoldArg::O442,
            cones: Vec::new(),
            cone_placement: ConePlacementArg::Far,
            orbifold_weights: OrbifoldWeightsArg::MeanValue,
            max_cones: o.max_cones,
            area_distortion: o.area_target,
            bff_boundary: BffBoundaryArg::Lengths,
            corners: Vec::new(),
            bff_extension: BffExtensionArg::Harmonic,
            bff_shift: o.bff_shift,
        }
    }
}
