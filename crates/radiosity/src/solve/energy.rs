//! Where the light went: emitted, absorbed by surfaces, still unshot, and lost (left the
//! scene through holes or openings, or hit nothing). `emitted = absorbed + unshot + lost`
//! up to rounding, per channel: a large `lost` in a closed room is the leak of section 8.2.
//! Light that reaches the back of a one-sided surface counts as lost too (nothing there
//! receives it). `lost` is not clipped at zero: a small negative value is the discretisation
//! error (point-sampled form factors of neighbouring elements sum to a little over 1).

use std::fmt;

use prism_core::Rgb;
use prism_core::color::luminance;

use crate::hierarchy::Discrete;

/// Power in watts per RGB channel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// Emitted by surfaces plus the direct light of point, spot and directional lights that
    /// reaches a surface.
    pub emitted: Rgb,
    pub absorbed: Rgb,
    pub unshot: Rgb,
    pub lost: Rgb,
}

impl Energy {
    /// The bookkeeping of an equilibrium solution: every element leaves `B A`, receives
    /// `H A` (irradiance `H`) and absorbs `(1 - rho) H A`; what left and arrived nowhere is
    /// lost.
    pub fn equilibrium(d: &Discrete, direct: &[Rgb], radiosity: &[Rgb], irradiance: &[Rgb]) -> Energy {
        let mut e = Energy::default();
        for i in 0..d.len() {
            let a = d.area[i];
            e.emitted += (d.emission[i] + direct[i]) * a;
            e.absorbed += (Rgb::ONE - d.rho[i]) * (irradiance[i] + direct[i]) * a;
            // All of B leaves; of it, the interreflected irradiance H arrived somewhere.
            e.lost += (radiosity[i] - irradiance[i]) * a;
        }
        e
    }

    /// The share of the emitted power (luminance) in each category.
    pub fn shares(&self) -> [f64; 3] {
        let t = luminance(self.emitted).max(1e-30) as f64;
        [
            luminance(self.absorbed) as f64 / t,
            luminance(self.unshot) as f64 / t,
            luminance(self.lost) as f64 / t,
        ]
    }
}

impl fmt::Display for Energy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [a, u, l] = self.shares();
        write!(
            f,
            "emitted {:.4} W, absorbed {:.1}%, unshot {:.2}%, lost {:.2}% (luminance)",
            luminance(self.emitted),
            a * 100.0,
            u * 100.0,
            l * 100.0
        )
    }
}
