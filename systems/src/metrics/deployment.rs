//! Deployment metrics of a net (docs/theory.md §5), observed over the packed state.
//!
//! * Area ratio: the quadrilateral of the four corner bullets projected on the plane normal to
//!   the travel direction `d` (shoelace formula), over the design area `a b`.
//! * Travel: the displacement of the centre of mass (threads and bullets) along `d` since the
//!   first observation. With the consistent mass, `∫ρA r dx = Σ_k w_k e_k` where
//!   `w_k = Σ_j M_jk` over the position rows `j` (the Hermite position shape functions sum to
//!   one), so `w = M 1_pos`, computed once; bullets are in `M`.
//! * Maximum area ratio and its time (the deployment time) and travel (traveling distance); the
//!   effective period and distance: the time and travel spans of the contiguous interval around
//!   the maximum where the ratio stays ≥ 0.8, crossing times linearly interpolated.

use crate::assembly::pattern::BlockPattern;
use snare_engine::state::{SlotKind, State};
use snare_engine::{Real, Vec3};

/// The threshold of the effective period (docs/theory.md §5).
pub const EFFECTIVE_RATIO: Real = 0.8;

/// What a deployment run reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DeploymentMetrics {
    /// Largest area ratio.
    pub max_area_ratio: Real,
    /// Time of the largest area ratio (s).
    pub deployment_time_s: Real,
    /// Travel of the centre of mass at that time (m).
    pub traveling_distance_m: Real,
    /// Time span with the ratio ≥ 0.8 around the maximum (s); 0 if it never gets there.
    pub effective_period_s: Real,
    /// Travel span over the same interval (m).
    pub effective_distance_m: Real,
}

/// Watches the corners and the centre of mass of a net.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DeploymentObserver {
    corners: [u32; 4],
    axes: (Vec3, Vec3, Vec3),
    design_area: Real,
    weights: Vec<Real>,
    total_mass: Real,
    start: Option<Real>,
    /// Samples `(time, area ratio, travel)`.
    pub samples: Vec<[Real; 3]>,
}

impl DeploymentObserver {
    /// Observe the net whose corner position slots are `corners` (counter-clockwise about `d`),
    /// with axes `(e₁, e₂, d)` and design area `design_area`; `mass` holds the slot-level
    /// values of the mass matrix in `pattern` ([`BlockPattern::scalar_part`]).
    pub fn new(
        st: &State,
        pattern: &BlockPattern,
        mass: &[Real],
        corners: [u32; 4],
        axes: (Vec3, Vec3, Vec3),
        design_area: Real,
    ) -> Self {
        let n = st.n_dofs();
        // The net only (threads and bullets): the debris slots come after every thread slot.
        let first_particle = st
            .particles
            .slots
            .first()
            .map_or(st.n_slots(), |&s| s as usize);
        let net = |s: usize| s < first_particle;
        let position = |s: usize| st.slot_kind[s] == SlotKind::Position;
        let ones: Vec<Real> = (0..n)
            .map(|i| (i % 3 == 0 && net(i / 3) && position(i / 3)) as u8 as Real)
            .collect();
        let mut w = vec![0.0; n];
        pattern.mul_mass(mass, &ones, &mut w);
        let weights: Vec<Real> = (0..st.n_slots()).map(|s| w[3 * s]).collect();
        let weights: Vec<Real> = (0..st.n_slots())
            .map(|s| if net(s) { weights[s] } else { 0.0 })
            .collect();
        let total_mass = (0..st.n_slots())
            .filter(|&s| position(s))
            .map(|s| weights[s])
            .sum();
        DeploymentObserver {
            corners,
            axes,
            design_area,
            weights,
            total_mass,
            start: None,
            samples: vec![],
        }
    }

    /// Projected area of the corner quadrilateral over the design area.
    pub fn area_ratio(&self, st: &State) -> Real {
        let (e1, e2, _) = self.axes;
        let p = self.corners.map(|s| {
            let x = State::slot(&st.q, s);
            (x.dot(e1), x.dot(e2))
        });
        let twice: Real = (0..4)
            .map(|i| {
                let (a, b) = (p[i], p[(i + 1) % 4]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum();
        0.5 * twice.abs() / self.design_area
    }

    /// Centre of mass along the travel direction (m).
    pub fn com_along_travel(&self, st: &State) -> Real {
        let d = self.axes.2;
        let m: Real = self
            .weights
            .iter()
            .enumerate()
            .map(|(s, w)| w * State::slot(&st.q, s as u32).dot(d))
            .sum();
        m / self.total_mass
    }

    /// Record a sample; returns `(area ratio, travel)`.
    pub fn observe(&mut self, st: &State) -> (Real, Real) {
        let com = self.com_along_travel(st);
        let start = *self.start.get_or_insert(com);
        let sample = [st.time, self.area_ratio(st), com - start];
        self.samples.push(sample);
        (sample[1], sample[2])
    }

    /// The metrics of the samples so far.
    pub fn metrics(&self) -> DeploymentMetrics {
        metrics(&self.samples)
    }
}

/// Metrics of samples `(t, ratio, travel)` (see the module docs).
pub fn metrics(samples: &[[Real; 3]]) -> DeploymentMetrics {
    let Some((peak, best)) = samples
        .iter()
        .enumerate()
        .max_by(|a, b| a.1[1].total_cmp(&b.1[1]))
    else {
        return DeploymentMetrics::default();
    };
    let mut out = DeploymentMetrics {
        max_area_ratio: best[1],
        deployment_time_s: best[0],
        traveling_distance_m: best[2],
        ..Default::default()
    };
    if best[1] < EFFECTIVE_RATIO {
        return out;
    }
    // Walk out from the peak to the crossings of 0.8 (or the ends of the record).
    let cross = |i: usize, j: usize| -> [Real; 3] {
        let (a, b) = (samples[i], samples[j]);
        let f = (EFFECTIVE_RATIO - a[1]) / (b[1] - a[1]);
        [
            a[0] + f * (b[0] - a[0]),
            EFFECTIVE_RATIO,
            a[2] + f * (b[2] - a[2]),
        ]
    };
    let mut lo = peak;
    while lo > 0 && samples[lo - 1][1] >= EFFECTIVE_RATIO {
        lo -= 1;
    }
    let first = if lo > 0 {
        cross(lo - 1, lo)
    } else {
        samples[0]
    };
    let mut hi = peak;
    while hi + 1 < samples.len() && samples[hi + 1][1] >= EFFECTIVE_RATIO {
        hi += 1;
    }
    let last = if hi + 1 < samples.len() {
        cross(hi, hi + 1)
    } else {
        samples[hi]
    };
    out.effective_period_s = last[0] - first[0];
    out.effective_distance_m = last[2] - first[2];
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_interpolate_the_effective_interval() {
        // A triangle bump: ratio 0 → 1 → 0 over t ∈ [0, 2], travel = 10 t.
        let samples: Vec<[Real; 3]> = (0..=20)
            .map(|i| {
                let t = i as Real * 0.1;
                [t, 1.0 - (t - 1.0).abs(), 10.0 * t]
            })
            .collect();
        let m = metrics(&samples);
        assert_eq!(m.max_area_ratio, 1.0);
        assert!((m.deployment_time_s - 1.0).abs() < 1e-12);
        assert!((m.traveling_distance_m - 10.0).abs() < 1e-12);
        // ≥ 0.8 for |t − 1| ≤ 0.2.
        assert!((m.effective_period_s - 0.4).abs() < 1e-12);
        assert!((m.effective_distance_m - 4.0).abs() < 1e-12);
        let low: Vec<[Real; 3]> = samples.iter().map(|s| [s[0], 0.5 * s[1], s[2]]).collect();
        assert_eq!(metrics(&low).effective_period_s, 0.0);
    }
}
