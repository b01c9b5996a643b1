"""Rows of the model-form calibration (crates/rodbox-diagnose/data/model_form_nulls.csv) from
diagnoses of other codes' null recordings at the true model with no model-form term
(`CALIBRATE=1 foreign_null DIR OUT truth`: the sd in diagnosis.json is then every other part of
the feature's sd: realisation scatter, recording noise, quantisation).
usage: model_form_rows.py NAME=OUT_DIR [NAME=OUT_DIR ...] > rows.csv"""
import json, sys
print("null,normal_stress_kpa,feature,recording,simulation,sd_other,scale")
for arg in sys.argv[1:]:
    name, out = arg.split("=", 1)
    res = json.load(open(f"{out}/diagnosis.json"))["residuals_before"]
    scale = {}
    for r in res:
        scale.setdefault(r["region"], []).append(abs(r["recording"]))
    for r in res:
        s = scale[r["region"]]
        print(f'{name},{r["normal_stress_kpa"]:.2f},{r["region"]},{r["recording"]:.6g},{r["simulation"]:.6g},{r["sd"]:.6g},{sum(s) / len(s):.6g}')
