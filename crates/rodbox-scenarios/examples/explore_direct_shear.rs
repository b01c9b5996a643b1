//! Runs a direct shear spec given as JSON (fields of `DirectShearSpec`, defaults for the rest)
//! and prints each test's peak, residual and dilation; with an output folder, also writes each
//! curve and rod snapshot as CSV. For exploring a rig by hand before it becomes a scenario file:
//!
//! ```sh
//! cargo run --release -p rodbox-scenarios --example explore_direct_shear -- '{"gap_m": 0.001}' /tmp/ds
//! ```

use rodbox_scenarios::direct_shear::{run, DirectShearSpec};
use rodbox_scenarios::RunControl;
use std::fmt::Write;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let spec: DirectShearSpec = serde_json::from_str(&args.next().unwrap_or_else(|| "{}".into()))?;
    let out = args.next();
    let r = run(&spec, &RunControl::default())?;
    for t in &r.tests {
        println!(
            "σ {:7.2} kPa: peak {:7.2} kPa at {:5.2} mm (τ/σ {:.3}), residual {:6.2} kPa, max dilation {:.3} mm, I {:.2e}",
            t.normal_stress_kpa,
            t.peak_stress_kpa,
            t.peak_displacement_mm,
            t.peak_stress_kpa / t.normal_stress_kpa,
            t.residual_stress_kpa,
            t.max_dilation_mm,
            t.quasi_static.inertial_number,
        );
    }
    println!("Mohr–Coulomb {:?}\nφ through the origin {:?}°", r.mohr_coulomb, r.phi_origin_deg);
    let Some(dir) = out else { return Ok(()) };
    std::fs::create_dir_all(&dir)?;
    for t in &r.tests {
        std::fs::write(format!("{dir}/{}.csv", t.curve.name), t.curve.to_csv())?;
        for sn in &t.snapshots {
            let mut csv = String::from("x_m,y_m,radius_m\n");
            for rod in &sn.rods {
                let _ = writeln!(csv, "{},{},{}", rod[0], rod[1], rod[2]);
            }
            std::fs::write(format!("{dir}/{}_u{:.2}mm.csv", t.curve.name, sn.shear_displacement_mm), csv)?;
        }
    }
    Ok(())
}
