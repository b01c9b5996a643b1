//! Probe of small retaining-wall tests: size, run time and K of one run, and optionally a
//! recording of it with 1 % Gaussian noise on the wall force (for `rodbox diagnose`).
//!
//! `cargo run -p rodbox-diagnose --example wall_probe -- COLUMNS LAYERS active|passive DH/H SEED [OUT.csv]`
//! with `PACK=hex|sq|dep` (default random, porosity 0.207), `STEP=k` (print every k-th sample),
//! `WF=μ` (wall friction; default the scenario's).
use rodbox_scenarios::wall::{run, BackfillPacking, WallMode, WallTestSpec};
use rodbox_scenarios::Control;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cols: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(30);
    let layers: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(8);
    let mode = if args.get(3).map(|s| s == "passive").unwrap_or(false) { WallMode::Passive } else { WallMode::Active };
    let ratio: f64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(0.01);
    let seed: u64 = args.get(5).and_then(|s| s.parse().ok()).unwrap_or(1);
    let mut s = WallTestSpec::default();
    s.columns = cols;
    s.layers = layers;
    s.mode = mode;
    s.active_max_ratio = ratio;
    s.passive_max_ratio = ratio;
    s.samples = 100;
    if let Some(wf) = std::env::var("WF").ok().and_then(|v| v.parse().ok()) {
        s.wall_friction = wf;
    }
    s.initial_jitter_m = 1e-4 * s.diameter;
    match std::env::var("PACK").as_deref() {
        Ok("hex") => {
            s.packing = BackfillPacking::Hexagonal;
            s.initial_jitter_m = 1e-4 * s.diameter;
            s.jitter_seed = seed;
        }
        Ok("sq") => s.packing = BackfillPacking::Square { diameter_spread_m: 1e-4, seed },
        Ok("dep") => s.packing = BackfillPacking::Deposited { seed, dispersion: 0.0 },
        _ => s.packing = BackfillPacking::Random { porosity: 0.207, seed, dispersion: 0.0 },
    }
    let r = run(&s, &Control::default()).unwrap();
    let b = &r.branches[0];
    println!(
        "{cols}x{layers} {:?} ratio {ratio} seed {seed}: H {:.4} m, k0 {:.3}, ka {:?} kp {:?}, settle {:.3} s, dt {:.2e}, steps {}, wall {:.2} s (branch {:.2} s) notes {:?}",
        mode, r.height_m, r.k0, r.ka, r.kp_peak, r.settle_time_s, r.dt_s, b.steps, r.wall_s, b.wall_s, r.notes
    );
    let k = b.curve.column("k_h").unwrap();
    let u = b.curve.column("displacement_ratio").unwrap();
    if let Some(out) = args.get(6) {
        let f = b.curve.column("wall_force_n").unwrap();
        let mut rng = rand_pcg::Pcg64::new(0xcafe_f00d_d15e_a5e5, seed as u128 | 1);
        let mut text = String::from("wall_displacement_mm,wall_force_N\n");
        for (x, fv) in u.iter().zip(&f) {
            use rand::Rng;
            let (a, c): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
            let n = (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * c).cos();
            text += &format!("{:.5},{:.6}\n", x * r.height_m * 1e3, fv + 0.01 * fv.abs() * n);
        }
        std::fs::write(out, text).unwrap();
    }
    for i in (0..k.len()).step_by(std::env::var("STEP").ok().and_then(|s| s.parse().ok()).unwrap_or(10)) {
        println!("  {:.5} mm {:.3}", u[i] * r.height_m * 1e3, k[i]);
    }
}
