//! `rodbox prove --foreign lammps|yade [--wall]`: the other code of the foreign proofs. The
//! library draws the cases, makes the instrument's recordings and diagnoses them
//! ([`rodbox_diagnose::foreign`], [`rodbox_diagnose::foreign_wall`]); starting `lmp` or `yade`
//! and keeping their files, which a library must not do, is here.

use super::diagnose::{run_proof, ProveArgs};
use anyhow::Result;
use rodbox_diagnose::foreign::ForeignCase;
use rodbox_diagnose::DiagnoseError;
use std::path::{Path, PathBuf};

/// `rodbox prove --foreign lammps|yade`: LAMMPS or YADE makes the direct-shear recordings (in
/// `OUT/<code>/case_<k>`), rodbox diagnoses them blind. The case selection, and for YADE every
/// case's arguments, are checked before the code is looked for, so a bad `--case` is refused
/// whether or not the code is installed.
pub(super) fn prove_foreign(a: ProveArgs, peer: Peer) -> Result<()> {
    use rodbox_diagnose::ForeignConfig;
    let full = if peer == Peer::Yade { ForeignConfig::yade() } else { ForeignConfig::default() };
    let mut cfg = if a.quick { full.reduced() } else { full };
    if !a.cases.is_empty() {
        cfg.only_cases = a.cases.clone();
    }
    for case in rodbox_diagnose::foreign::plan_cases(&cfg)? {
        peer.direct_shear_args(&case, cfg.normal_stresses_pa[0])?;
    }
    let what = format!("prove --foreign {}", peer.cli_name());
    let Some(exe) = peer.available(&a, &what) else { return Ok(()) };
    let mut code = PeerRuns { exe, dir: a.out.join(peer.cli_name()), peer };
    run_proof(&a.out, a.quiet, &what, |ctl| rodbox_diagnose::prove_foreign(&cfg, &mut code, ctl), |d| d.report())
}

/// The other code of a foreign proof: `lmp` or `yade` run in `DIR/case_<k>/<code>` (the input,
/// the adhesion table, the code's records, dumps and logs), the instrument's recordings (and
/// packings) kept in `DIR/case_<k>`.
struct PeerRuns {
    exe: PathBuf,
    dir: PathBuf,
    peer: Peer,
}

/// Which code a [`PeerRuns`] starts (`--foreign lammps|yade`).
#[derive(Clone, Copy, Debug, PartialEq, clap::ValueEnum)]
pub(super) enum Peer {
    Lammps,
    Yade,
}

impl Peer {
    fn name(self) -> &'static str {
        match self {
            Peer::Lammps => "LAMMPS",
            Peer::Yade => "YADE",
        }
    }

    /// Its name on the command line (`--foreign NAME`) and in the output folder.
    fn cli_name(self) -> &'static str {
        match self {
            Peer::Lammps => "lammps",
            Peer::Yade => "yade",
        }
    }

    /// The executable of `a` for this code if it runs; else None, with `what` (the proof) printed
    /// as skipped and why.
    fn available(self, a: &ProveArgs, what: &str) -> Option<PathBuf> {
        use rodbox_diagnose::foreign::{code_available, lammps_available};
        let (exe, avail) = match self {
            Peer::Lammps => (&a.lmp, lammps_available(&a.lmp)),
            Peer::Yade => (&a.yade, code_available(&a.yade, "--version", "YADE", "yade")),
        };
        match avail {
            Ok(()) => Some(exe.clone()),
            Err(why) => {
                println!("{what} skipped: {why}");
                None
            }
        }
    }

    /// The direct-shear rig's input: its file name in the case folder and its text.
    fn direct_shear_input(self) -> (&'static str, &'static str) {
        use rodbox_diagnose::foreign::{DIRECT_SHEAR_IN, DIRECT_SHEAR_PY};
        match self {
            Peer::Lammps => ("direct-shear.in", DIRECT_SHEAR_IN),
            Peer::Yade => ("direct-shear.py", DIRECT_SHEAR_PY),
        }
    }

    /// The arguments of one direct-shear run of `case` at `sigma_pa`.
    fn direct_shear_args(self, case: &ForeignCase, sigma_pa: f64) -> Result<Vec<String>, DiagnoseError> {
        use rodbox_diagnose::foreign::{lammps_args, yade_args};
        match self {
            Peer::Lammps => Ok(lammps_args(sigma_pa, &case.vars)),
            Peer::Yade => yade_args(sigma_pa, case),
        }
    }

    /// The wall test's input: its file name in the case folder and its text.
    fn wall_input(self) -> (&'static str, &'static str) {
        use rodbox_diagnose::foreign_wall::{WALL_IN, WALL_PY};
        match self {
            Peer::Lammps => ("wall.in", WALL_IN),
            Peer::Yade => ("wall.py", WALL_PY),
        }
    }

    /// The arguments of one branch of a wall case.
    fn wall_args(
        self,
        case: &rodbox_diagnose::foreign_wall::WallForeignCase,
        passive: bool,
        records: usize,
    ) -> Result<Vec<String>, DiagnoseError> {
        use rodbox_diagnose::foreign_wall::{wall_lammps_args, wall_yade_args};
        match self {
            Peer::Lammps => Ok(wall_lammps_args(passive, records, &case.vars)),
            Peer::Yade => wall_yade_args(passive, records, case),
        }
    }
}

impl PeerRuns {
    fn case_dir(&self, case: usize) -> PathBuf {
        self.dir.join(format!("case_{case}"))
    }

    /// One branch of the wall proof: run, or read back where its run finished with the same input
    /// and arguments (its `done_MODE.txt`), so an interrupted proof loses no run of the other
    /// code; returns `rec_MODE.csv`.
    fn branch(&self, dir: &Path, passive: bool, args: &[String]) -> Result<String, DiagnoseError> {
        let mode = if passive { "passive" } else { "active" };
        let (rec, done) = (dir.join(format!("rec_{mode}.csv")), dir.join(format!("done_{mode}.txt")));
        let stamp = format!("{}\n{}", args.join(" "), self.peer.wall_input().1);
        if std::fs::read_to_string(&done).ok().as_deref() != Some(stamp.as_str()) {
            run_peer(&self.exe, self.peer, dir, args, mode)?;
            rodbox::output::write_atomic(&done, &stamp).map_err(|e| DiagnoseError::Input(format!("{e:#}")))?;
        }
        std::fs::read_to_string(&rec).map_err(|e| io_err(&rec, e))
    }
}

fn io_err(p: &Path, e: std::io::Error) -> DiagnoseError {
    DiagnoseError::Input(format!("foreign proof, {}: {e}", p.display()))
}

impl rodbox_diagnose::foreign::ForeignCode for PeerRuns {
    fn run(&mut self, case: &ForeignCase, stresses_pa: &[f64]) -> Result<Vec<(String, String)>, DiagnoseError> {
        use rayon::prelude::*;
        use rodbox_diagnose::foreign::lammps_outputs;
        let args: Vec<Vec<String>> =
            stresses_pa.iter().map(|&sg| self.peer.direct_shear_args(case, sg)).collect::<Result<_, _>>()?;
        let dir = self.case_dir(case.case).join(self.peer.cli_name());
        std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
        let (name, text) = self.peer.direct_shear_input();
        let input = dir.join(name);
        std::fs::write(&input, text).map_err(|e| io_err(&input, e))?;
        if let Some(t) = &case.adhesion_table {
            let p = dir.join("adhesion.table");
            std::fs::write(&p, t).map_err(|e| io_err(&p, e))?;
        }
        stresses_pa
            .par_iter()
            .zip(&args)
            .map(|(&sg, args)| {
                let out = run_peer(&self.exe, self.peer, &dir, args, &format!("SIG = {sg:.0} Pa"))?;
                if self.peer == Peer::Yade {
                    // LAMMPS writes its log itself (`-log`); YADE's is its output
                    let log = dir.join(format!("log_{sg:.0}.txt"));
                    std::fs::write(&log, out).map_err(|e| io_err(&log, e))?;
                }
                let (rec, dump) = lammps_outputs(sg);
                let rd = |n: &str| std::fs::read_to_string(dir.join(n)).map_err(|e| io_err(&dir.join(n), e));
                Ok((rd(&rec)?, rd(&dump)?))
            })
            .collect()
    }

    fn keep(
        &mut self,
        case: &ForeignCase,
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

/// Runs `exe ARGS` in `dir`; returns the code's output (stdout, then stderr); an error names
/// `what` (the run) and the tail of that output (YADE's script errors go to stderr).
fn run_peer(exe: &Path, peer: Peer, dir: &Path, args: &[String], what: &str) -> Result<String, DiagnoseError> {
    let out = std::process::Command::new(exe)
        .current_dir(dir)
        .args(args)
        .output()
        .map_err(|e| DiagnoseError::Input(format!("foreign proof: cannot run {}: {e}", exe.display())))?;
    let text = format!("{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if !out.status.success() {
        let tail: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).rev().take(5).collect();
        return Err(DiagnoseError::Input(format!(
            "{} failed at {what} in {}: {}",
            peer.name(),
            dir.display(),
            tail.join(" | ")
        )));
    }
    Ok(text)
}

/// `rodbox prove --foreign lammps|yade --wall`: LAMMPS or YADE makes both branches of each case
/// (in `OUT/<code>/case_<k>`), rodbox diagnoses them blind.
pub(super) fn prove_foreign_wall(a: ProveArgs, peer: Peer) -> Result<()> {
    use rodbox_diagnose::WallForeignConfig;
    let what = format!("prove --foreign {} --wall", peer.cli_name());
    let Some(exe) = peer.available(&a, &what) else { return Ok(()) };
    let full = if peer == Peer::Yade { WallForeignConfig::yade()? } else { WallForeignConfig::full()? };
    let mut cfg = if a.quick { full.reduced() } else { full };
    if !a.cases.is_empty() {
        cfg.only_cases = a.cases;
    }
    let mut code = PeerRuns { exe, dir: a.out.join(peer.cli_name()), peer };
    let run = |ctl: &rodbox_scenarios::Control| rodbox_diagnose::prove_foreign_wall(&cfg, &mut code, ctl);
    run_proof(&a.out, a.quiet, &what, run, |d| d.report())
}

impl rodbox_diagnose::foreign_wall::WallForeignCode for PeerRuns {
    fn run(
        &mut self,
        case: &rodbox_diagnose::foreign_wall::WallForeignCase,
        records: [usize; 2],
    ) -> Result<[String; 2], DiagnoseError> {
        let dir = self.case_dir(case.case).join(self.peer.cli_name());
        std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
        let (name, text) = self.peer.wall_input();
        let input = dir.join(name);
        std::fs::write(&input, text).map_err(|e| io_err(&input, e))?;
        let args = [self.peer.wall_args(case, false, records[0])?, self.peer.wall_args(case, true, records[1])?];
        let (act, pas) = rayon::join(|| self.branch(&dir, false, &args[0]), || self.branch(&dir, true, &args[1]));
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
