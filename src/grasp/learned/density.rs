//! The query density (eq. 3): candidate link poses from a new object's features and
//! the contact models, and the kernel sum over them (a normal kernel on position, a
//! von Mises-Fisher kernel on the rotation).

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Rotation3, Translation3, UnitQuaternion, Vector3};

use super::{ContactModel, LearnedParams, ModelEntry, feature_pose, load};
use crate::grasp::features::SurfaceFeatures;
use crate::rng::Rng;
use crate::robot::Pose;

/// `log` of the normalised von Mises-Fisher density on the unit quaternions (S^3) with
/// concentration `kappa`, symmetric in `q` and `-q`, at `dot = q . mu`:
/// `C(kappa) (exp(kappa dot) + exp(-kappa dot)) / 2`, `C = kappa / (4 pi^2 I_1(kappa))`.
pub fn log_rotation_kernel(dot: f64, kappa: f64) -> f64 {
    let d = dot.abs();
    // log((e^{k d} + e^{-k d}) / 2) = k d + log((1 + e^{-2 k d}) / 2)
    let log_cosh = kappa * d + ((1.0 + (-2.0 * kappa * d).exp()) / 2.0).ln();
    kappa.ln() - (4.0 * std::f64::consts::PI * std::f64::consts::PI).ln() - log_bessel_i1(kappa)
        + log_cosh
}

/// `log I_1(x)` for x > 0: the series below 20, the asymptotic expansion above.
pub(super) fn log_bessel_i1(x: f64) -> f64 {
    if x < 20.0 {
        let h = x / 2.0;
        let (mut term, mut sum) = (h, h);
        for k in 1..200 {
            term *= h * h / (k as f64 * (k + 1) as f64);
            sum += term;
            if term < 1e-17 * sum {
                break;
            }
        }
        sum.ln()
    } else {
        // I_1(x) ~ e^x / sqrt(2 pi x) (1 - 3/(8x) - 15/(128 x^2) - 315/(3072 x^3))
        let s = 1.0 - 3.0 / (8.0 * x) - 15.0 / (128.0 * x * x) - 315.0 / (3072.0 * x * x * x);
        x - 0.5 * (2.0 * std::f64::consts::PI * x).ln() + s.ln()
    }
}

/// The concentration whose kernel has about `width` rad of rotation as its standard
/// deviation: `q . mu = cos(theta / 2) ~ 1 - theta^2 / 8`, so `kappa = 4 / width^2`.
pub(super) fn kappa_of(width: f64) -> f64 {
    4.0 / (width * width)
}

/// The query density of one link on the new object (eq. 3).
pub(super) struct Query {
    pub(super) positions: Vec<[f64; 3]>,
    pub(super) rotations: Vec<UnitQuaternion<f64>>,
    /// Normalised (sum 1); and their running sum, for sampling.
    pub(super) weights: Vec<f64>,
    pub(super) cumulative: Vec<f64>,
    pub(super) tree: Option<ImmutableKdTree<f64, 3>>,
    pub(super) hand_from_link: Pose,
}

impl Query {
    pub(super) fn new(
        model: &ContactModel,
        f: &SurfaceFeatures,
        picks: &[usize],
        p: &LearnedParams,
    ) -> Query {
        let (mut positions, mut rotations, mut weights) = (Vec::new(), Vec::new(), Vec::new());
        let entries: Vec<(Pose, &ModelEntry)> = model
            .entries
            .iter()
            .map(|e| (load(&e.feature_from_link), e))
            .collect();
        let s2 = 2.0 * p.curvature_bandwidth * p.curvature_bandwidth;
        for &k in picks {
            let v = feature_pose(f, k);
            let r = f.curvature[k];
            for (u, e) in &entries {
                let dr = (r[0] - e.curvature[0]).powi(2) + (r[1] - e.curvature[1]).powi(2);
                let w = e.weight * (-dr / s2).exp();
                if w < 1e-4 {
                    continue;
                }
                let s = v * u;
                let t = s.translation.vector;
                positions.push([t.x, t.y, t.z]);
                rotations.push(UnitQuaternion::from_rotation_matrix(&s.rotation));
                weights.push(w);
            }
        }
        let total: f64 = weights.iter().sum();
        if total > 0.0 {
            weights.iter_mut().for_each(|w| *w /= total);
        }
        // at most `max_query` kernels: low-variance resampling by weight (each kept one
        // then weighs the same), so the density keeps its shape at a bounded cost
        if weights.len() > p.max_query {
            let m = p.max_query;
            let (mut pos2, mut rot2) = (Vec::with_capacity(m), Vec::with_capacity(m));
            let mut acc = 0.0;
            let mut i = 0;
            for k in 0..m {
                let u = (k as f64 + 0.5) / m as f64;
                while i + 1 < weights.len() && acc + weights[i] < u {
                    acc += weights[i];
                    i += 1;
                }
                pos2.push(positions[i]);
                rot2.push(rotations[i]);
            }
            positions = pos2;
            rotations = rot2;
            weights = vec![1.0 / m as f64; m];
        }
        let mut acc = 0.0;
        let cumulative = weights
            .iter()
            .map(|w| {
                acc += w;
                acc
            })
            .collect();
        let tree = (!positions.is_empty())
            .then(|| ImmutableKdTree::<f64, 3>::new_from_slice(&positions).ok())
            .flatten();
        Query {
            positions,
            rotations,
            weights,
            cumulative,
            tree,
            hand_from_link: load(&model.hand_from_link),
        }
    }

    pub(super) fn is_empty(&self) -> bool {
        self.tree.is_none()
    }

    /// `log` of the density at `object_from_link` (a floor far below any kernel).
    pub(super) fn log_density(&self, s: &Pose, p: &LearnedParams, kappa: f64) -> f64 {
        let Some(tree) = &self.tree else {
            return 0.0;
        };
        let t = s.translation.vector;
        let q = UnitQuaternion::from_rotation_matrix(&s.rotation);
        let sig = p.position_bandwidth;
        let r = 3.0 * sig;
        let norm3 = -1.5 * (2.0 * std::f64::consts::PI * sig * sig).ln();
        // log-sum-exp in one pass: the running largest term and the sum scaled to it
        let (mut best, mut sum) = (f64::NEG_INFINITY, 0.0f64);
        for n in tree
            .query(&[t.x, t.y, t.z])
            .within::<SquaredEuclidean<f64>>(r * r)
            .unsorted()
            .execute()
        {
            let m = n.item as usize;
            let lp = norm3 - n.distance / (2.0 * sig * sig);
            let dot = q.coords.dot(&self.rotations[m].coords);
            let l = self.weights[m].ln() + lp + log_rotation_kernel(dot, kappa);
            if l > best {
                sum = sum * (best - l).exp() + 1.0;
                best = l;
            } else {
                sum += (l - best).exp();
            }
        }
        if sum == 0.0 {
            return -60.0;
        }
        (best + sum.ln()).max(-60.0)
    }

    /// A link pose drawn from the density (a candidate, then the kernel's noise).
    pub(super) fn sample(&self, rng: &mut Rng, p: &LearnedParams) -> Pose {
        let u = rng.uniform(0.0, *self.cumulative.last().unwrap_or(&1.0));
        let m = self
            .cumulative
            .partition_point(|c| *c < u)
            .min(self.positions.len() - 1);
        let t = Vector3::from(self.positions[m]);
        jitter(
            &Pose::from_parts(
                Translation3::from(t),
                self.rotations[m].to_rotation_matrix(),
            ),
            rng,
            p.position_bandwidth,
            p.rotation_bandwidth * 0.5,
        )
    }
}

/// A pose moved by a normal step of `sigma_t` m and a rotation of about `sigma_r` rad.
pub(super) fn jitter(s: &Pose, rng: &mut Rng, sigma_t: f64, sigma_r: f64) -> Pose {
    let g = |rng: &mut Rng| {
        // Box-Muller
        let (a, b) = (
            rng.uniform(1e-12, 1.0),
            rng.uniform(0.0, std::f64::consts::TAU),
        );
        (-2.0 * a.ln()).sqrt() * b.cos()
    };
    let dt = Vector3::new(g(rng), g(rng), g(rng)) * sigma_t;
    let dr = Vector3::new(g(rng), g(rng), g(rng)) * sigma_r;
    Pose::from_parts(
        Translation3::from(s.translation.vector + dt),
        Rotation3::new(dr) * s.rotation,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    pub(super) fn the_rotation_kernel_integrates_to_one_over_the_unit_quaternions() {
        // Monte Carlo over S^3 (uniform: normalised 4-d Gaussians), area 2 pi^2
        let mut rng = Rng::new(11);
        let g = |rng: &mut Rng| {
            let (a, b) = (
                rng.uniform(1e-12, 1.0),
                rng.uniform(0.0, std::f64::consts::TAU),
            );
            (-2.0 * a.ln()).sqrt() * b.cos()
        };
        for width in [0.5, 1.0, 2.0] {
            let kappa = kappa_of(width);
            let mu = nalgebra::Vector4::new(0.3, -0.1, 0.5, 0.8).normalize();
            let n = 400_000;
            let mut sum = 0.0;
            for _ in 0..n {
                let q = nalgebra::Vector4::new(g(&mut rng), g(&mut rng), g(&mut rng), g(&mut rng))
                    .normalize();
                sum += log_rotation_kernel(q.dot(&mu), kappa).exp();
            }
            let integral = sum / n as f64 * 2.0 * std::f64::consts::PI.powi(2);
            assert!((integral - 1.0).abs() < 0.03, "width {width}: {integral}");
        }
        // the series and the asymptotic form of I_1 meet at 20
        assert!((log_bessel_i1(19.999_999) - log_bessel_i1(20.0)).abs() < 1e-4);
    }
}
