//! The background drag on the fluctuating velocity (the velocity relative
//! to the imposed profile, whatever the drive): its law, as the parameters
//! name it, and the drag it resolves to.

use serde::{Deserialize, Serialize};

/// How the background drag depends on the particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum DragLaw {
    /// Force `-C c`, the same coefficient for every particle.
    #[default]
    Uniform,
    /// Force `-C (m_i / <m>) c`: the same rate for every particle.
    Mass,
}

/// Relative to what the background drag acts (`shear.drag_frame`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum DragFrame {
    /// The imposed linear profile: the drag pulls every particle toward
    /// `shear_rate (y - ly/2)`, as the paper's drivers do.
    #[default]
    Imposed,
    /// The local mean flow: the imposed profile plus the mean fluctuation
    /// of the particle's slab of the height (slabs about one mean diameter
    /// thick, means weighted by the drag coefficients), so that the drag
    /// damps only the fluctuations about the flow there and no longer
    /// penalises a departure from the imposed profile (a band, layers
    /// sliding past each other).
    Local,
}

/// A background drag on each particle's fluctuating velocity `c`: the
/// force `-zeta_i m_i c`, with the rate `zeta_i` as the law says.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Drag {
    /// No drag.
    #[default]
    None,
    /// The same coefficient `C` (mass/time) for every particle: force `-C
    /// c`, so light particles are damped faster (rate `C / m_i`). The
    /// paper's drivers do this.
    Coefficient(f64),
    /// The same rate `zeta` (1/time) for every particle: force `-zeta m_i
    /// c`, proportional to the mass.
    Rate(f64),
}

impl Drag {
    /// The drag of coefficient `c` (mass/time) under `law`; the mass law at
    /// the rate that gives a particle of mass `mean_mass` that coefficient.
    pub fn new(law: DragLaw, c: f64, mean_mass: f64) -> Self {
        if c == 0.0 {
            return Self::None;
        }
        match law {
            DragLaw::Uniform => Self::Coefficient(c),
            DragLaw::Mass => Self::Rate(c / mean_mass),
        }
    }

    /// The drag rate on a particle of inverse mass `inv_mass`, 1/time.
    #[inline(always)]
    pub fn rate(&self, inv_mass: f64) -> f64 {
        match *self {
            Self::None => 0.0,
            Self::Coefficient(c) => c * inv_mass,
            Self::Rate(z) => z,
        }
    }

    /// Whether there is any drag.
    #[inline(always)]
    pub fn is_some(&self) -> bool {
        *self != Self::None
    }
}
