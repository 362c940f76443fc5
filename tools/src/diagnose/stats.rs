//! The statistics of the diagnosis: error measures, a model-free noise
//! floor, the residual correlation tests of Rahideh et al. (2008,
//! section 5, after Billings and Voon 1986), a whiteness test, the
//! Bayesian information criterion, and a residual spectrum.

/// Root mean square of `r`.
pub fn rms(r: &[f64]) -> f64 {
    (r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64).sqrt()
}

/// `r` with every NaN (a sample not measured) replaced by 0: for the
/// statistics of a residual that need a time series (correlations,
/// whiteness, spectra), where a missing row then adds nothing.
pub fn zero_filled(r: &[f64]) -> Vec<f64> {
    r.iter()
        .map(|v| if v.is_nan() { 0.0 } else { *v })
        .collect()
}

/// The values of `r` that are not NaN (the measured rows of a residual).
pub fn measured(r: &[f64]) -> Vec<f64> {
    r.iter().copied().filter(|v| !v.is_nan()).collect()
}

/// The factor by which a least-squares deviation computed as if the rows
/// were independent is inflated for the residuals' serial correlation:
/// sqrt(tau) for the larger integrated autocorrelation time tau of the
/// channels' `residuals` (NaN where not measured), tau = 1 + 2 sum_k
/// rho_k over lags k up to Sokal's window (the first M with M >= 5
/// tau(M); Sokal 1997, "Monte Carlo methods in statistical mechanics",
/// section 3): the effective-sample-size correction of a mean, which is
/// (1 + r) / (1 - r) for AR(1) rows of lag-1 correlation r. An encoder
/// record's residual is far from independent (a beam held at one angle
/// keeps one rounding error for seconds).
pub fn correlation_inflation(residuals: [&[f64]; 2]) -> f64 {
    residuals
        .iter()
        .map(|r| integrated_autocorrelation_time(&measured(r)).sqrt())
        .fold(1.0, f64::max)
}

/// The integrated autocorrelation time of `e` with Sokal's window (see
/// [`correlation_inflation`]), at least 1; 1 for fewer than 3 values or
/// a constant series.
pub fn integrated_autocorrelation_time(e: &[f64]) -> f64 {
    let n = e.len();
    if n < 3 {
        return 1.0;
    }
    let m = mean(e);
    let d: Vec<f64> = e.iter().map(|v| v - m).collect();
    let c0: f64 = d.iter().map(|v| v * v).sum();
    if c0 == 0.0 {
        return 1.0;
    }
    let mut tau = 1.0;
    for lag in 1..n / 2 {
        let c: f64 = d[..n - lag].iter().zip(&d[lag..]).map(|(a, b)| a * b).sum();
        tau += 2.0 * c / c0;
        if lag as f64 >= 5.0 * tau {
            break;
        }
    }
    tau.max(1.0)
}

/// Largest absolute value of `r`.
pub fn max_abs(r: &[f64]) -> f64 {
    r.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The median of `v` (NaN-free input).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The standard deviation of white measurement noise on a slowly varying
/// signal `y`, estimated without any model: the second difference
/// d[k] = y[k+1] - 2 y[k] + y[k-1] of white noise of variance s^2 has
/// variance 6 s^2, while a signal whose dynamics are far below the
/// sampling rate contributes almost nothing to it (a pitch swing of 0.3 rad
/// at 0.3 Hz sampled at 100 Hz: 1e-4 rad, against 5e-3 rad of noise).
/// The estimate is the mean square of d over 6, with the rows where the
/// signal itself jumps trimmed: those farther than 5 robust deviations
/// (1.4826 times the median absolute deviation) from the median. A plain
/// median absolute deviation would be biased low by encoder quantization
/// (d then takes a few discrete values, and the median falls on one of
/// them: about 9 % low for a quantum of 0.75 noise deviations); the mean
/// square is not, as quantization adds its q^2/12 to the variance of every
/// sample and so to the noise any model is left with. Trimming at 5
/// deviations removes 6e-7 of a Gaussian's samples and a negligible share
/// of its variance. A second difference that touches a missing sample
/// (NaN) is skipped.
pub fn noise_floor(y: &[f64]) -> f64 {
    if y.len() < 3 {
        return 0.0;
    }
    let d2: Vec<f64> = y
        .windows(3)
        .map(|w| w[2] - 2.0 * w[1] + w[0])
        .filter(|d| !d.is_nan())
        .collect();
    if d2.is_empty() {
        return 0.0;
    }
    let m = median(&d2);
    let dev: Vec<f64> = d2.iter().map(|v| (v - m).abs()).collect();
    // A quantized record of a resting beam can have a zero MAD: then the
    // plain mean square, untrimmed.
    let limit = 5.0 * 1.4826 * median(&dev);
    let kept: Vec<f64> = d2
        .iter()
        .copied()
        .filter(|v| limit == 0.0 || (v - m).abs() <= limit)
        .collect();
    let ms = kept.iter().map(|v| v * v).sum::<f64>() / kept.len().max(1) as f64;
    (ms / 6.0).sqrt()
}

/// The quantization step of an encoder channel `y`, detected from the
/// record alone, or 0 where `y` shows none. An encoder of q per count
/// writes only multiples of q (plus an offset where the angle was zeroed
/// elsewhere), so every increment between rows is a whole number of
/// counts: the smallest non-zero increment is q, and at least
/// [`QUANTIZED_SHARE`] of the non-zero increments lie within 0.02 q of a
/// multiple of it. A channel with continuous noise fails the second
/// test (its smallest increment is a tiny fraction of the others, which
/// are then almost never near its multiples); a smooth simulated signal
/// fails it the same way. Increments below 1e-9 of the channel's range
/// count as zero (decimal rounding of a CSV written with a few digits).
/// Fewer than 10 non-zero increments: no step is claimed.
pub fn quantization_step(y: &[f64]) -> f64 {
    let finite: Vec<f64> = y.iter().copied().filter(|v| v.is_finite()).collect();
    let range = finite.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let zero = 1e-9 * range.max(f64::MIN_POSITIVE);
    let steps: Vec<f64> = finite
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > zero)
        .collect();
    if steps.len() < 10 {
        return 0.0;
    }
    let q = steps.iter().copied().fold(f64::INFINITY, f64::min);
    let on_grid = steps
        .iter()
        .filter(|d| {
            let counts = *d / q;
            (counts - counts.round()).abs() <= 0.02
        })
        .count();
    if on_grid as f64 >= QUANTIZED_SHARE * steps.len() as f64 {
        q
    } else {
        0.0
    }
}

/// The share of a channel's non-zero increments that must be whole
/// multiples of the smallest for [`quantization_step`] to call it
/// quantized: 95 % (a few glitches or a rescaled segment aside).
pub const QUANTIZED_SHARE: f64 = 0.95;

/// The noise floor of a channel quantized by `step` (0: not quantized):
/// the model-free estimate of [`noise_floor`], but never below the
/// standard deviation step / sqrt(12) of the rounding error, the least
/// any model of the continuous angle is left with (uniform on
/// [-step/2, step/2]). On an encoder record whose angle sits on one count
/// for many rows the second differences are mostly zero and the estimate
/// alone falls to nothing (1e-17 rad on a PRBS record of a 4096-count
/// rig); the bound keeps every ratio to the floor meaningful.
pub fn quantized_noise_floor(y: &[f64], step: f64) -> f64 {
    noise_floor(y).max(step / 12f64.sqrt())
}

/// The share of `residual`'s rows that the rounding of an encoder of
/// `step` explains: |residual| <= 0.55 step (half a count, and 10 % for
/// the model's own error and the simulation's tolerance). A model that
/// follows the true angle leaves every row within half a count of the
/// measurement; its residual is then no white noise (a beam at rest
/// leaves the same rounding error for seconds), so the whiteness and
/// correlation tests do not apply to it, and this share does instead.
pub fn share_within_resolution(residual: &[f64], step: f64) -> f64 {
    if step <= 0.0 || residual.is_empty() {
        return 0.0;
    }
    let within = residual.iter().filter(|r| r.abs() <= 0.55 * step).count();
    within as f64 / residual.len() as f64
}

/// The normalised cross-correlation of Rahideh et al. (2008), section 5:
/// phi_ab(tau) = sum_t (a_t - mean a)(b_{t+tau} - mean b)
///               / sqrt(sum (a - mean a)^2 sum (b - mean b)^2)
/// for tau = -max_lag..=max_lag (index tau + max_lag). Zero where either
/// series is constant.
pub fn cross_correlation(a: &[f64], b: &[f64], max_lag: usize) -> Vec<f64> {
    let n = a.len().min(b.len());
    let (ma, mb) = (mean(&a[..n]), mean(&b[..n]));
    let da: Vec<f64> = a[..n].iter().map(|v| v - ma).collect();
    let db: Vec<f64> = b[..n].iter().map(|v| v - mb).collect();
    let norm =
        (da.iter().map(|v| v * v).sum::<f64>() * db.iter().map(|v| v * v).sum::<f64>()).sqrt();
    (0..=2 * max_lag)
        .map(|i| {
            let tau = i as isize - max_lag as isize;
            if norm == 0.0 {
                return 0.0;
            }
            let s: f64 = (0..n)
                .filter_map(|t| {
                    let u = t as isize + tau;
                    (u >= 0 && (u as usize) < n).then(|| da[t] * db[u as usize])
                })
                .sum();
            s / norm
        })
        .collect()
}

/// The asymptotic 95 % confidence band of a correlation estimated from
/// `n` samples of white, independent series: +-1.96/sqrt(n) (Rahideh et al. (2008),
/// section 5).
pub fn band95(n: usize) -> f64 {
    1.96 / (n.max(1) as f64).sqrt()
}

/// One correlation test of Rahideh et al. (2008) over lags -L..=L.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrelationTest {
    /// What is correlated with what, e.g. "phi(e, e)" or "phi(Um^2', e)".
    pub name: String,
    /// phi at tau = -L..=L.
    pub values: Vec<f64>,
    /// The 95 % band, +-1.96/sqrt(N).
    pub band: f64,
    /// Number of lags tested (tau = 0 excluded for the auto-correlations).
    pub lags_tested: usize,
    /// How many of them fall outside the band.
    pub outside: usize,
    /// The lag of the largest |phi| among those tested, and its value.
    pub peak: (isize, f64),
}

impl CorrelationTest {
    fn new(name: String, values: Vec<f64>, n: usize, skip_zero: bool) -> CorrelationTest {
        let max_lag = (values.len() / 2) as isize;
        let band = band95(n);
        let tested: Vec<(isize, f64)> = values
            .iter()
            .enumerate()
            .map(|(i, &v)| (i as isize - max_lag, v))
            .filter(|&(tau, _)| !(skip_zero && tau == 0))
            .collect();
        let outside = tested.iter().filter(|(_, v)| v.abs() > band).count();
        let peak = tested.iter().copied().fold((0isize, 0.0f64), |p, q| {
            if q.1.abs() > p.1.abs() {
                q
            } else {
                p
            }
        });
        CorrelationTest {
            name,
            values,
            band,
            lags_tested: tested.len(),
            outside,
            peak,
        }
    }

    /// Whether the test passes as a family at the 95 % level: every
    /// tested lag within the Bonferroni-corrected band
    /// z(1 - 0.025/L)/sqrt(N) (about 3.0/sqrt(N) for L = 40 lags), so that
    /// white residuals pass with probability at least 0.95. The bond-graph paper's
    /// per-lag band (1.96/sqrt(N)) is `band`; about 5 % of lags of white
    /// residuals fall outside it by chance, so it cannot be a pass rule on
    /// its own.
    pub fn passes(&self) -> bool {
        let z = normal_quantile(1.0 - 0.025 / self.lags_tested.max(1) as f64);
        self.peak.1.abs() <= self.band * z / 1.96
    }
}

/// The five correlation tests of Rahideh et al. (2008) (after Billings and Voon) for a
/// residual `e` and one input `u`, each over tau = -L..=L:
/// phi(e, e) = delta(tau); phi(u, e) = 0; phi(u^2', e) = 0;
/// phi(u^2', e^2) = 0; phi(e, e u) = delta(tau) for tau >= 0,
/// where u^2' is u^2 minus its mean. The auto-correlation comes once per
/// residual: pass `with_auto = false` for the second input.
pub fn correlation_tests(
    e: &[f64],
    u: &[f64],
    input_name: &str,
    max_lag: usize,
    with_auto: bool,
) -> Vec<CorrelationTest> {
    let n = e.len();
    let u2: Vec<f64> = u.iter().map(|v| v * v).collect();
    let e2: Vec<f64> = e.iter().map(|v| v * v).collect();
    let eu: Vec<f64> = e.iter().zip(u).map(|(a, b)| a * b).collect();
    let mut tests = Vec::new();
    if with_auto {
        tests.push(CorrelationTest::new(
            "phi(e, e)".into(),
            cross_correlation(e, e, max_lag),
            n,
            true,
        ));
    }
    let x = input_name;
    tests.push(CorrelationTest::new(
        format!("phi({x}, e)"),
        cross_correlation(u, e, max_lag),
        n,
        false,
    ));
    tests.push(CorrelationTest::new(
        format!("phi({x}^2', e)"),
        cross_correlation(&u2, e, max_lag),
        n,
        false,
    ));
    tests.push(CorrelationTest::new(
        format!("phi({x}^2', e^2)"),
        cross_correlation(&u2, &e2, max_lag),
        n,
        false,
    ));
    let mut eeu = CorrelationTest::new(
        format!("phi(e, e {x})"),
        cross_correlation(e, &eu, max_lag),
        n,
        false,
    );
    // Only tau >= 1 is tested for phi(e, e u) (tau = 0 is not zero in
    // general; negative lags are not part of the test).
    let half: Vec<f64> = eeu.values[max_lag + 1..].to_vec();
    eeu.lags_tested = half.len();
    eeu.outside = half.iter().filter(|v| v.abs() > eeu.band).count();
    eeu.peak = half
        .iter()
        .enumerate()
        .map(|(i, &v)| (i as isize + 1, v))
        .fold(
            (0isize, 0.0f64),
            |p, q| if q.1.abs() > p.1.abs() { q } else { p },
        );
    tests.push(eeu);
    tests
}

/// The Ljung-Box portmanteau statistic of `e` over lags 1..=L,
/// Q = N (N + 2) sum_k rho_k^2 / (N - k), chi-square with L degrees of
/// freedom for white residuals; returned with its p-value.
pub fn ljung_box(e: &[f64], lags: usize) -> (f64, f64) {
    let n = e.len() as f64;
    let rho = cross_correlation(e, e, lags);
    let q = n
        * (n + 2.0)
        * (1..=lags)
            .map(|k| rho[lags + k].powi(2) / (n - k as f64))
            .sum::<f64>();
    (q, chi2_survival(q, lags as f64))
}

/// The complementary error function (Numerical Recipes' erfcc, fractional
/// error below 1.2e-7 everywhere).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// The standard normal quantile z(p), 0 < p < 1, by bisection on
/// [`erfc`] (accurate to 1e-9 in z within the erfc approximation).
pub fn normal_quantile(p: f64) -> f64 {
    let (mut lo, mut hi) = (-40.0, 40.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if 1.0 - 0.5 * erfc(mid / std::f64::consts::SQRT_2) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// P(X > x) for X chi-square with `k` degrees of freedom, by the
/// Wilson-Hilferty cube-root normal approximation (good to a few 1e-3 in
/// probability for k >= 1; used for reporting, not for decisions).
pub fn chi2_survival(x: f64, k: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let v = 2.0 / (9.0 * k);
    let z = ((x / k).cbrt() - (1.0 - v)) / v.sqrt();
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// The Bayesian information criterion of a fit of two output channels
/// with Gaussian errors of unknown variance per channel (the variances
/// concentrated out):
/// BIC = sum_c n_c ln(SSE_c / n_c) + k ln(n_1 + n_2),
/// with k the number of fitted parameters. Lower is better; a difference
/// of 10 is "very strong" evidence (Kass and Raftery 1995). A channel of
/// no rows (an angle the record does not measure) adds nothing.
pub fn bic(sse: [f64; 2], n: [usize; 2], k: usize) -> f64 {
    let fit: f64 = (0..2)
        .filter(|&c| n[c] > 0)
        .map(|c| n[c] as f64 * (sse[c].max(f64::MIN_POSITIVE) / n[c] as f64).ln())
        .sum();
    fit + k as f64 * ((n[0] + n[1]) as f64).ln()
}

/// An autoregressive model of order `order` fitted to `e` by Yule-Walker
/// (Levinson-Durbin recursion on the biased autocovariance, which keeps
/// the fitted model stable): the coefficients a_1..a_p of
/// e[t] = sum_j a_j e[t-j] + w[t] (Box and Jenkins, ch. 7).
pub fn ar_fit(e: &[f64], order: usize) -> Vec<f64> {
    let n = e.len();
    if n == 0 {
        return Vec::new();
    }
    let m = mean(e);
    let acov: Vec<f64> = (0..=order.min(n - 1))
        .map(|k| (k..n).map(|t| (e[t] - m) * (e[t - k] - m)).sum::<f64>() / n as f64)
        .collect();
    let mut v = acov[0];
    let mut a: Vec<f64> = Vec::with_capacity(order);
    for k in 1..acov.len() {
        if v <= 0.0 {
            break;
        }
        let reflection = (acov[k]
            - a.iter()
                .enumerate()
                .map(|(j, aj)| aj * acov[k - 1 - j])
                .sum::<f64>())
            / v;
        let prev = a.clone();
        for (j, aj) in a.iter_mut().enumerate() {
            *aj = prev[j] - reflection * prev[k - 2 - j];
        }
        a.push(reflection);
        v *= 1.0 - reflection * reflection;
    }
    a
}

/// The mean square of `e` prewhitened by the AR coefficients `a`:
/// w[t] = e[t] - sum_j a_j e[t-j], over t >= p (conditional on the first
/// p rows).
pub fn prewhitened_mean_square(e: &[f64], a: &[f64]) -> f64 {
    let p = a.len();
    if e.len() <= p {
        return 0.0;
    }
    let s: f64 = (p..e.len())
        .map(|t| {
            let w = e[t]
                - a.iter()
                    .enumerate()
                    .map(|(j, aj)| aj * e[t - 1 - j])
                    .sum::<f64>();
            w * w
        })
        .sum();
    s / (e.len() - p) as f64
}

/// The residual's share of variance per frequency band, from a Welch
/// periodogram (Hann windows of `segment` samples, half overlap) on the
/// mean sample interval `dt`: (frequency in Hz, power density in
/// rad^2/Hz) for each frequency bin up to Nyquist.
pub fn welch_psd(e: &[f64], dt: f64, segment: usize) -> Vec<(f64, f64)> {
    let m = segment.min(e.len()).max(8);
    let window: Vec<f64> = (0..m)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / m as f64).cos())
        .collect();
    let wpow: f64 = window.iter().map(|w| w * w).sum();
    let bins = m / 2 + 1;
    let mut psd = vec![0.0; bins];
    let mut segments = 0usize;
    let mut start = 0;
    while start + m <= e.len() {
        let seg = &e[start..start + m];
        let mu = mean(seg);
        for (k, p) in psd.iter_mut().enumerate() {
            let (mut re, mut im) = (0.0, 0.0);
            for (i, (&x, &w)) in seg.iter().zip(&window).enumerate() {
                let a = -2.0 * std::f64::consts::PI * (k * i) as f64 / m as f64;
                re += (x - mu) * w * a.cos();
                im += (x - mu) * w * a.sin();
            }
            // One-sided density: doubled except at DC and Nyquist.
            let one_sided = if k == 0 || 2 * k == m { 1.0 } else { 2.0 };
            *p += one_sided * (re * re + im * im) * dt / wpow;
        }
        segments += 1;
        start += m / 2;
    }
    psd.iter()
        .enumerate()
        .map(|(k, p)| (k as f64 / (m as f64 * dt), p / segments.max(1) as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible Gaussian sequence (xorshift64* and Box-Muller).
    fn gaussian(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut uniform = move || {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            ((s.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let (a, b) = (uniform(), uniform());
                (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
            })
            .collect()
    }

    /// White rows have tau = 1; AR(1) rows of coefficient r have tau =
    /// (1 + r) / (1 - r) (sum of r^|k| over all lags), 19 for r = 0.9;
    /// an angle held on one rounding error for runs of 50 rows has the
    /// triangular correlation 1 - k/50, tau = 1 + 2 (49 - 49/2) = 50, the
    /// run's length; NaN rows are skipped.
    #[test]
    fn integrated_autocorrelation_times_of_known_processes() {
        let white = gaussian(20000, 5);
        let tau = integrated_autocorrelation_time(&white);
        assert!((tau - 1.0).abs() < 0.1, "{tau}");
        let mut ar = vec![0.0; 20000];
        for k in 1..ar.len() {
            ar[k] = 0.9 * ar[k - 1] + white[k];
        }
        let tau = integrated_autocorrelation_time(&ar);
        assert!((tau - 19.0).abs() < 3.0, "{tau}");
        let held: Vec<f64> = (0..20000).map(|k| white[k / 50]).collect();
        let tau = integrated_autocorrelation_time(&held);
        assert!((tau - 50.0).abs() < 8.0, "{tau}");
        let mut gappy = white.clone();
        gappy[10] = f64::NAN;
        let inflation = correlation_inflation([&gappy, &ar]);
        assert!((inflation - 19f64.sqrt()).abs() < 0.4, "{inflation}");
        assert_eq!(integrated_autocorrelation_time(&[1.0, 1.0, 1.0]), 1.0);
    }

    #[test]
    fn rms_and_max_of_a_hand_case() {
        assert_eq!(rms(&[3.0, -4.0]), (12.5f64).sqrt());
        assert_eq!(max_abs(&[3.0, -4.0, 1.0]), 4.0);
        assert_eq!(median(&[3.0, 1.0, 2.0, 10.0]), 2.5);
    }

    #[test]
    fn white_noise_autocorrelation_stays_in_the_band_about_95_percent_of_lags() {
        // 20 independent series of 4000 samples, 50 lags each: 1000 lags.
        // For white noise each lag is outside +-1.96/sqrt(N) with
        // probability 0.05: expect 50, binomial sd 6.9; accept 30..75.
        let mut outside = 0;
        let mut family_fails = 0;
        for seed in 1..=20u64 {
            let e = gaussian(4000, seed * 7919);
            family_fails += usize::from(!correlation_tests(&e, &e, "e", 20, true)[0].passes());
            let phi = cross_correlation(&e, &e, 50);
            assert!((phi[50] - 1.0).abs() < 1e-12, "phi(0) = 1");
            let band = band95(e.len());
            outside += phi[51..].iter().filter(|v| v.abs() > band).count();
        }
        assert!((30..=75).contains(&outside), "{outside} of 1000 outside");
        // The family-wise rule fails white noise with probability <= 0.05:
        // of 20 series, 4 or more failures has probability < 0.02.
        assert!(
            family_fails <= 3,
            "{family_fails} of 20 white series failed"
        );
    }

    #[test]
    fn correlated_residuals_and_input_dependence_fail_the_tests() {
        let n = 4000;
        let w = gaussian(n, 42);
        // AR(1) residual with coefficient 0.5: rho_1 = 0.5, far outside.
        let mut e = vec![0.0; n];
        for k in 1..n {
            e[k] = 0.5 * e[k - 1] + w[k];
        }
        let u = gaussian(n, 43);
        let tests = correlation_tests(&e, &u, "U", 20, true);
        assert!(!tests[0].passes());
        assert!((tests[0].peak.1 - 0.5).abs() < 0.05, "{:?}", tests[0].peak);
        assert!(tests[1].passes(), "independent input: {:?}", tests[1]);
        // A residual that contains the input's square at lag 3 fails phi(u^2', e).
        let e2: Vec<f64> = (0..n)
            .map(|k| w[k] + if k >= 3 { u[k - 3].powi(2) } else { 0.0 })
            .collect();
        let t = correlation_tests(&e2, &u, "U", 20, false);
        assert!(
            !t[1].passes() && t[1].name == "phi(U^2', e)",
            "{:?}",
            t[1].name
        );
        assert_eq!(t[1].peak.0, 3);
        let (q, p) = ljung_box(&w, 20);
        assert!(p > 0.001, "white: Q = {q}, p = {p}");
        assert!(ljung_box(&e, 20).1 < 1e-6);
    }

    #[test]
    fn bic_matches_a_hand_computed_case() {
        // n = (10, 10), SSE = (2.5, 0.4), k = 3:
        // 10 ln 0.25 + 10 ln 0.04 + 3 ln 20.
        let expected = 10.0 * 0.25f64.ln() + 10.0 * 0.04f64.ln() + 3.0 * 20f64.ln();
        assert!((bic([2.5, 0.4], [10, 10], 3) - expected).abs() < 1e-12);
        // One more parameter must buy a factor exp(ln(20)/10) in SSE of a
        // channel to break even.
        let f = (20f64.ln() / 10.0).exp();
        assert!((bic([2.5 / f, 0.4], [10, 10], 4) - expected).abs() < 1e-12);
    }

    #[test]
    fn noise_floor_recovers_the_noise_on_a_slow_signal() {
        let w = gaussian(10000, 5);
        let y: Vec<f64> = (0..10000)
            .map(|k| (k as f64 * 0.01 * 0.5).sin() + 2e-3 * w[k])
            .collect();
        let s = noise_floor(&y);
        assert!((s / 2e-3 - 1.0).abs() < 0.05, "{s}");
        // Quantized to 1.53e-3 rad (4096 counts per turn): the noise any
        // model is left with has the variance s^2 + q^2/12.
        let q = 2.0 * std::f64::consts::PI / 4096.0;
        let yq: Vec<f64> = y.iter().map(|v| (v / q).round() * q).collect();
        let expected = (4e-6 + q * q / 12.0).sqrt();
        let s = noise_floor(&yq);
        assert!((s / expected - 1.0).abs() < 0.03, "{s} against {expected}");
    }

    #[test]
    fn quantization_step_is_found_on_encoder_records_and_not_on_noise() {
        let q = 2.0 * std::f64::consts::PI / 4096.0;
        // A PRBS-like swing sampled at 100 Hz, rounded to counts and
        // zeroed at an arbitrary angle: the offset is no multiple of q.
        let y: Vec<f64> = (0..1500)
            .map(|k| {
                let t = k as f64 * 0.01;
                let angle = 0.2 * (0.7 * t).sin() + 0.05 * (3.1 * t).sin();
                (angle / q).round() * q - 0.3127
            })
            .collect();
        let found = quantization_step(&y);
        assert!((found / q - 1.0).abs() < 1e-6, "{found} against {q}");
        // The floor: the second-difference estimate is far below the
        // rounding error's deviation, the bound holds it there.
        assert!(noise_floor(&y) < 0.5 * q / 12f64.sqrt());
        let floor = quantized_noise_floor(&y, found);
        assert!((floor - q / 12f64.sqrt()).abs() < 1e-12);
        // Continuous noise on the same swing: no step.
        let w = gaussian(1500, 9);
        let noisy: Vec<f64> = (0..1500)
            .map(|k| 0.2 * (0.7 * k as f64 * 0.01).sin() + 1e-3 * w[k])
            .collect();
        assert_eq!(quantization_step(&noisy), 0.0);
        // A channel that never moves: no step claimed.
        assert_eq!(quantization_step(&[0.5; 100]), 0.0);
    }

    #[test]
    fn the_share_within_resolution_counts_rows_within_half_a_count() {
        let q = 0.01;
        let r = [
            0.0, 0.004, -0.005, 0.0054, 0.006, -0.02, 0.001, 0.0, 0.0, 0.0,
        ];
        assert!((share_within_resolution(&r, q) - 0.8).abs() < 1e-12);
        assert_eq!(share_within_resolution(&r, 0.0), 0.0);
    }

    #[test]
    fn chi2_and_erfc_match_tables() {
        assert!((erfc(1.0) - 0.157_299_2).abs() < 1e-6);
        assert!((erfc(-1.0) - 1.842_700_8).abs() < 1e-6);
        // chi2(20) 95 % point is 31.41; chi2(1) 95 % point is 3.841.
        assert!((chi2_survival(31.41, 20.0) - 0.05).abs() < 0.003);
        assert!((chi2_survival(3.841, 1.0) - 0.05).abs() < 0.005);
        assert!((normal_quantile(0.975) - 1.959_964).abs() < 1e-5);
        assert!((normal_quantile(1.0 - 0.025 / 40.0) - 3.227).abs() < 2e-3);
    }

    #[test]
    fn ar_fit_recovers_the_coefficients_and_prewhitens_to_the_driving_noise() {
        // AR(2) e[k] = 1.2 e[k-1] - 0.5 e[k-2] + w[k], var(w) = 1: an
        // order-4 fit finds the two coefficients (the others near zero),
        // and the prewhitened residual has the driving noise's variance,
        // while the raw variance is (1 + 0.5)/((1 - 0.5)((1 + 0.5)^2 - 1.2^2)).
        let n = 20000;
        let w = gaussian(n, 7);
        let mut e = vec![0.0; n];
        for k in 2..n {
            e[k] = 1.2 * e[k - 1] - 0.5 * e[k - 2] + w[k];
        }
        let raw = e.iter().map(|v| v * v).sum::<f64>() / n as f64;
        let expected_raw = 1.5 / (0.5 * (1.5f64.powi(2) - 1.44));
        assert!(
            (raw / expected_raw - 1.0).abs() < 0.1,
            "{raw} {expected_raw}"
        );
        let a = ar_fit(&e, 4);
        assert!(
            (a[0] - 1.2).abs() < 0.03 && (a[1] + 0.5).abs() < 0.03,
            "{a:?}"
        );
        assert!(a[2].abs() < 0.03 && a[3].abs() < 0.03, "{a:?}");
        let v = prewhitened_mean_square(&e, &a);
        assert!((v - 1.0).abs() < 0.04, "{v}");
        // White noise: nothing to whiten.
        let v = prewhitened_mean_square(&w, &ar_fit(&w, 4));
        let var = w.iter().map(|x| x * x).sum::<f64>() / n as f64;
        assert!((v / var - 1.0).abs() < 0.003, "{v} {var}");
    }

    #[test]
    fn welch_finds_a_sine_and_integrates_to_the_variance() {
        let dt = 0.01;
        let e: Vec<f64> = (0..8192)
            .map(|k| (2.0 * std::f64::consts::PI * 2.0 * k as f64 * dt).sin())
            .collect();
        let psd = welch_psd(&e, dt, 512);
        let peak = psd
            .iter()
            .fold((0.0f64, 0.0f64), |p, &q| if q.1 > p.1 { q } else { p });
        assert!((peak.0 - 2.0).abs() < 0.2, "{peak:?}");
        let df = psd[1].0 - psd[0].0;
        let var: f64 = psd.iter().map(|p| p.1 * df).sum();
        assert!((var - 0.5).abs() < 0.02, "{var}");
    }
}
