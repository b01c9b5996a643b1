//! What the examples share: reading a folder of direct shear recordings and writing a
//! diagnosis (the library reads and writes no files; the examples, like the binary, do).

use rodbox_diagnose::{parse_recording, CaseInput, Diagnosis};
use std::path::Path;

/// The recordings `sigma_<Pa>.csv` of `dir`, sorted by name, each with its packing
/// `settled_positions_sigma_<Pa>.csv` where there is one.
pub fn read_folder(dir: &Path) -> Vec<CaseInput> {
    let mut recs: Vec<_> = std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().map(|n| n.to_string_lossy().starts_with("sigma_")).unwrap_or(false))
        .collect();
    recs.sort();
    recs.iter()
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let text = std::fs::read_to_string(p).expect("recording");
            let recording = parse_recording(&text, &name, None, &[]).expect("recording");
            let q = dir.join(format!("settled_positions_{name}"));
            let packing = q
                .exists()
                .then(|| rodbox_packing::parse_csv(&std::fs::read_to_string(&q).expect("packing")).expect("packing"));
            CaseInput { recording, packing }
        })
        .collect()
}

/// Writes `diagnosis.json` and the report files of `d` into `out`.
pub fn write(out: &Path, d: &Diagnosis) {
    std::fs::create_dir_all(out).expect("out");
    std::fs::write(out.join("diagnosis.json"), serde_json::to_string_pretty(d).expect("json")).expect("write");
    for f in d.report() {
        std::fs::write(out.join(&f.name), f.text).expect("write");
    }
}
