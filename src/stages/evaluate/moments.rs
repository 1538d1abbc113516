//! The control-variate estimate of a texel's union from its rays, where the
//! exact union and the slices do not apply (`--overlap-planes 0`).
//!
//! Why a module of its own: it is the one estimator of [`super::union`]
//! that uses the rays' counts of the sum's occluders, k, beside their
//! blocked indicator v, and it is self-contained arithmetic.

/// Sums over one texel's rays of v (the ray is blocked, as the ray tracer
/// sees it) and of k (the front faces, copies included, it meets within δ:
/// the occluders of the sum), for the control-variate estimate.
#[derive(Default)]
pub(super) struct Moments {
    n: f64,
    v: f64,
    k: f64,
    kk: f64,
    vk: f64,
}

impl Moments {
    pub(super) fn add(&mut self, k: u32, v: bool) {
        let (v, k) = (v as u32 as f64, k as f64);
        self.n += 1.0;
        self.v += v;
        self.k += k;
        self.kk += k * k;
        self.vk += v * k;
    }

    /// The union from these rays and the exact sum `s`, whose ray estimate
    /// is the mean of k: mean(v) + c·(s − mean(k)), with c = Cov(v, k) /
    /// Var(k) from the same rays (clamped to [0, 1]), the coefficient of
    /// least variance. c = 1 is the sum less the mean double count
    /// mean((k − 1)₊), exact where no two occluders overlap; c = 0 is plain
    /// ray tracing, better where layers cover the same directions again and
    /// again (then v hardly varies while k does).
    pub(super) fn union(&self, s: f32) -> f32 {
        let n = self.n.max(1.0);
        let (mv, mk) = (self.v / n, self.k / n);
        let var_k = self.kk / n - mk * mk;
        let cov = self.vk / n - mv * mk;
        let c = if var_k > 1e-12 {
            (cov / var_k).clamp(0.0, 1.0)
        } else {
            1.0
        };
        (mv + c * (s as f64 - mk)) as f32
    }
}
