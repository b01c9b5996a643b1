//! `rodbox prove --foreign lammps [--wall]`: the other code of the foreign proofs. The library
//! draws the cases, makes the instrument's recordings and diagnoses them
//! ([`rodbox_diagnose::foreign`], [`rodbox_diagnose::foreign_wall`]); starting `lmp` and keeping
//! its files, which a library must not do, is here.

use super::diagnose::{run_proof, ProveArgs};
use anyhow::Result;
use rodbox_diagnose::DiagnoseError;
use std::path::{Path, PathBuf};

/// `rodbox prove --foreign lammps`: LAMMPS makes the recordings (in `OUT/lammps/case_<k>`), rodbox
/// diagnoses them blind.
pub(super) fn prove_foreign(a: ProveArgs) -> Result<()> {
    if let Err(why) = rodbox_diagnose::foreign::lammps_available(&a.lmp) {
        println!("prove --foreign lammps skipped: {why}");
        return Ok(());
    }
    let mut cfg =
        if a.quick { rodbox_diagnose::ForeignConfig::quick() } else { rodbox_diagnose::ForeignConfig::default() };
    if !a.cases.is_empty() {
        cfg.only_cases = a.cases;
    }
    let mut code = LammpsRuns { lmp: a.lmp, dir: a.out.join("lammps") };
    run_proof(
        &a.out,
        a.quiet,
        "prove --foreign lammps",
        |ctl| rodbox_diagnose::prove_foreign(&cfg, &mut code, ctl),
        |d| d.report(),
    )
}

/// The other code of both foreign proofs: `lmp` run in `DIR/case_<k>/lammps` (the input, the
/// adhesion table, LAMMPS's records, dumps and logs), the instrument's recordings (and packings)
/// kept in `DIR/case_<k>`.
struct LammpsRuns {
    lmp: PathBuf,
    dir: PathBuf,
}

impl LammpsRuns {
    fn case_dir(&self, case: usize) -> PathBuf {
        self.dir.join(format!("case_{case}"))
    }

    /// One branch of the wall proof: run, or read back where its run finished with the same input
    /// and arguments (its `done_MODE.txt`), so an interrupted proof loses no LAMMPS run; returns
    /// `rec_MODE.csv`.
    fn branch(&self, dir: &Path, passive: bool, args: &[String]) -> Result<String, DiagnoseError> {
        let mode = if passive { "passive" } else { "active" };
        let (rec, done) = (dir.join(format!("rec_{mode}.csv")), dir.join(format!("done_{mode}.txt")));
        let stamp = format!("{}\n{}", args.join(" "), rodbox_diagnose::foreign_wall::WALL_IN);
        if std::fs::read_to_string(&done).ok().as_deref() != Some(stamp.as_str()) {
            run_lmp(&self.lmp, dir, args, mode)?;
            rodbox::output::write_atomic(&done, &stamp).map_err(|e| DiagnoseError::Input(format!("{e:#}")))?;
        }
        std::fs::read_to_string(&rec).map_err(|e| io_err(&rec, e))
    }
}

fn io_err(p: &Path, e: std::io::Error) -> DiagnoseError {
    DiagnoseError::Input(format!("foreign proof, {}: {e}", p.display()))
}

impl rodbox_diagnose::foreign::ForeignCode for LammpsRuns {
    fn run(
        &mut self,
        case: &rodbox_diagnose::foreign::ForeignCase,
        stresses_pa: &[f64],
    ) -> Result<Vec<(String, String)>, DiagnoseError> {
        use rayon::prelude::*;
        use rodbox_diagnose::foreign::{lammps_args, lammps_outputs, DIRECT_SHEAR_IN};
        let dir = self.case_dir(case.case).join("lammps");
        std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
        let input = dir.join("direct-shear.in");
        std::fs::write(&input, DIRECT_SHEAR_IN).map_err(|e| io_err(&input, e))?;
        if let Some(t) = &case.adhesion_table {
            let p = dir.join("adhesion.table");
            std::fs::write(&p, t).map_err(|e| io_err(&p, e))?;
        }
        stresses_pa
            .par_iter()
            .map(|&sg| {
                run_lmp(&self.lmp, &dir, &lammps_args(sg, &case.vars), &format!("SIG = {sg:.0} Pa"))?;
                let (rec, dump) = lammps_outputs(sg);
                let rd = |n: &str| std::fs::read_to_string(dir.join(n)).map_err(|e| io_err(&dir.join(n), e));
                Ok((rd(&rec)?, rd(&dump)?))
            })
            .collect()
    }

    fn keep(
        &mut self,
        case: &rodbox_diagnose::foreign::ForeignCase,
        made: &[rodbox_diagnose::foreign::MadeRecording],
    ) -> Result<(), DiagnoseError> {
        let dir = self.case_dir(case.case);
        for m in made {
            for (p, text) in
                [(dir.join(&m.name), &m.recording), (dir.join(format!("settled_positions_{}", m.name)), &m.packing)]
            {
                std::fs::write(&p, text).map_err(|e| io_err(&p, e))?;
            }
        }
        Ok(())
    }
}

/// Runs `lmp ARGS` in `dir`; an error names `what` (the run) and the tail of LAMMPS's output.
fn run_lmp(lmp: &Path, dir: &Path, args: &[String], what: &str) -> Result<(), DiagnoseError> {
    let out = std::process::Command::new(lmp)
        .current_dir(dir)
        .args(args)
        .output()
        .map_err(|e| DiagnoseError::Input(format!("foreign proof: cannot run {}: {e}", lmp.display())))?;
    if !out.status.success() {
        let tail: Vec<String> = String::from_utf8_lossy(&out.stdout).lines().rev().take(5).map(String::from).collect();
        return Err(DiagnoseError::Input(format!(
            "LAMMPS failed at {what} in {}: {}",
            dir.display(),
            tail.join(" | ")
        )));
    }
    Ok(())
}

/// `rodbox prove --foreign lammps --wall`: LAMMPS makes both branches of each case (in
/// `OUT/lammps/case_<k>`), rodbox diagnoses them blind.
pub(super) fn prove_foreign_wall(a: ProveArgs) -> Result<()> {
    if let Err(why) = rodbox_diagnose::foreign::lammps_available(&a.lmp) {
        println!("prove --foreign lammps --wall skipped: {why}");
        return Ok(());
    }
    use rodbox_diagnose::WallForeignConfig;
    let mut cfg = if a.quick { WallForeignConfig::quick()? } else { WallForeignConfig::full()? };
    if !a.cases.is_empty() {
        cfg.only_cases = a.cases;
    }
    let mut code = LammpsRuns { lmp: a.lmp, dir: a.out.join("lammps") };
    let run = |ctl: &rodbox_scenarios::Control| rodbox_diagnose::prove_foreign_wall(&cfg, &mut code, ctl);
    run_proof(&a.out, a.quiet, "prove --foreign lammps --wall", run, |d| d.report())
}

impl rodbox_diagnose::foreign_wall::WallForeignCode for LammpsRuns {
    fn run(
        &mut self,
        case: &rodbox_diagnose::foreign_wall::WallForeignCase,
        records: [usize; 2],
    ) -> Result<[String; 2], DiagnoseError> {
        use rodbox_diagnose::foreign_wall::{wall_lammps_args, WALL_IN};
        let dir = self.case_dir(case.case).join("lammps");
        std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
        let input = dir.join("wall.in");
        std::fs::write(&input, WALL_IN).map_err(|e| io_err(&input, e))?;
        let (act, pas) = rayon::join(
            || self.branch(&dir, false, &wall_lammps_args(false, records[0], &case.vars)),
            || self.branch(&dir, true, &wall_lammps_args(true, records[1], &case.vars)),
        );
        Ok([act?, pas?])
    }

    fn keep(
        &mut self,
        case: &rodbox_diagnose::foreign_wall::WallForeignCase,
        made: &[(String, String)],
    ) -> Result<(), DiagnoseError> {
        let dir = self.case_dir(case.case);
        for (name, text) in made {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|e| io_err(&p, e))?;
        }
        Ok(())
    }
}
