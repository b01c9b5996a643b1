//! The rate verdict on synthetic feature vectors: it must not fire on realisation scatter (one
//! feature far out among many is chance), must fire on a change of the whole vector, and must not
//! name the rate when the slower run does not move toward the recording.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rodbox_diagnose::rate::{pooled_realisation_sd, rate_verdict};
use rodbox_diagnose::NF;

fn gauss(rng: &mut Pcg64) -> f64 {
    let (u1, u2): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Three curves whose features scale with the normal stress; realisation sd 3 % of each feature.
fn truth() -> Vec<[f64; NF]> {
    [1.0, 4.0, 8.0].iter().map(|k| [50.0 * k, 20.0 * k, 1.0, 5.0 * k, 15.0 * k, 0.3, 0.25, 80.0 * k]).collect()
}

fn realise(t: &[[f64; NF]], rng: &mut Pcg64) -> Vec<[f64; NF]> {
    t.iter().map(|f| std::array::from_fn(|j| f[j] * (1.0 + 0.03 * gauss(rng)))).collect()
}

/// The sd estimated from 3 seed runs per curve, as the diagnosis does.
fn estimated_sd(t: &[[f64; NF]], rng: &mut Pcg64) -> (Vec<[f64; NF]>, usize) {
    let runs: Vec<Vec<[f64; NF]>> = (0..3).map(|_| realise(t, rng)).collect();
    let mean: Vec<[f64; NF]> =
        (0..t.len()).map(|c| std::array::from_fn(|j| runs.iter().map(|r| r[c][j]).sum::<f64>() / 3.0)).collect();
    let var: Vec<[f64; NF]> = (0..t.len())
        .map(|c| std::array::from_fn(|j| runs.iter().map(|r| (r[c][j] - mean[c][j]).powi(2)).sum::<f64>() / 2.0))
        .collect();
    pooled_realisation_sd(&mean, &var, 3, &[0.0; NF])
}

#[test]
fn rate_is_not_named_on_realisation_scatter() {
    let t = truth();
    let mut rng = Pcg64::seed_from_u64(11);
    let z0 = [1.0; NF];
    let trials = 200;
    let mut fired = 0;
    let mut single_over_2sd = 0;
    for _ in 0..trials {
        let (sd, nu) = estimated_sd(&t, &mut rng);
        let base = realise(&t, &mut rng);
        let slow = realise(&t, &mut rng);
        let r = rate_verdict(&base, &slow, &sd, nu, &z0, &z0);
        fired += r.changed as usize;
        single_over_2sd += (r.max_change_sd > 2.0) as usize;
    }
    // the old rule (one feature > 2 sd) fires on most null trials; the vector test at ~1 %
    assert!(single_over_2sd > trials / 4, "old rule fired {single_over_2sd}/{trials}");
    assert!(fired <= trials * 3 / 100, "vector test fired {fired}/{trials} on scatter alone");
}

#[test]
fn rate_is_named_on_a_real_change_toward_the_recording_only() {
    let t = truth();
    let mut rng = Pcg64::seed_from_u64(12);
    let (sd, nu) = estimated_sd(&t, &mut rng);
    let base = realise(&t, &mut rng);
    // a rate effect: every feature 12 % lower at half speed (4 realisation sd each; with the sd
    // known from 3 seeds only, 8 % = 2.7 sd on every feature is not yet significant at 99 %)
    let slow: Vec<[f64; NF]> = base.iter().map(|f| std::array::from_fn(|j| f[j] * 0.88)).collect();
    // the base misses the recording by +3 sd on each feature; slower halves the miss
    let zb = [3.0; NF];
    let zs = [1.5; NF];
    let r = rate_verdict(&base, &slow, &sd, nu, &zb, &zs);
    assert!(r.changed && r.toward_recording && r.sensitive, "{r:?}");
    // the same change away from the recording: changed, not indicated
    let r = rate_verdict(&base, &slow, &sd, nu, &zb, &[4.5; NF]);
    assert!(r.changed && !r.toward_recording && !r.sensitive, "{r:?}");
    // toward the recording but within the scatter: not indicated
    let tiny: Vec<[f64; NF]> = base.iter().map(|f| std::array::from_fn(|j| f[j] * 1.002)).collect();
    let r = rate_verdict(&base, &tiny, &sd, nu, &zb, &zs);
    assert!(!r.changed && !r.sensitive, "{r:?}");
    // one feature far out (5 sd) among 24 is not a change of the vector ...
    let mut one = base.clone();
    one[1][3] += 5.0 * std::f64::consts::SQRT_2 * sd[1][3];
    let r = rate_verdict(&base, &one, &sd, nu, &zb, &zs);
    assert!(r.max_change_sd > 4.5 && !r.changed, "{r:?}");
    // ... but a gross one (20 sd) is
    one[1][3] += 15.0 * std::f64::consts::SQRT_2 * sd[1][3];
    assert!(rate_verdict(&base, &one, &sd, nu, &zb, &zs).changed);
}
