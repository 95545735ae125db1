//! `examples/whole-body/squat.toml` takes its inputs, and only those, from the first
//! repetition of the OpenCap squat of subject2 (../shared/data/opencap): the subject's
//! stature and mass, the start posture (the first frame through the OpenSim mapping),
//! the squat depth (the pelvis height at the repetition's bottom, as the `pelvis_z` of
//! that frame) and the repetition's duration. Skipped when the data is missing.

use motus_model::builtin::builtin_spec;
use motus_model::file::{build_model, scale_model};
use motus_model::mapping::builtin_opensim_mapping;
use motus_report::compare_motion::{read_storage, StorageFile};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// One repetition of a squat trial: the frames of its start, bottom and end. The squat
/// phases are where the OpenSim pelvis height is 0.1 m or more below its height in the
/// first frame; the first repetition runs from the first frame through the first phase
/// (its bottom is the lowest frame there) to the highest frame before the second phase.
pub fn first_repetition(storage: &StorageFile) -> (usize, usize, usize) {
    let ty = storage
        .columns
        .iter()
        .position(|c| c == "pelvis_ty")
        .unwrap();
    let h: Vec<f64> = storage.values.iter().map(|r| r[ty]).collect();
    let down: Vec<bool> = h.iter().map(|&v| v < h[0] - 0.1).collect();
    let first_down = down.iter().position(|&d| d).expect("a squat");
    let first_up = first_down + down[first_down..].iter().position(|&d| !d).unwrap();
    let second_down = first_up + down[first_up..].iter().position(|&d| d).unwrap();
    let lowest = |a: usize, b: usize| (a..b).min_by(|&i, &k| h[i].total_cmp(&h[k])).unwrap();
    let highest = |a: usize, b: usize| (a..b).max_by(|&i, &k| h[i].total_cmp(&h[k])).unwrap();
    (
        0,
        lowest(first_down, first_up),
        highest(first_up, second_down),
    )
}

#[test]
fn the_squat_example_takes_its_inputs_from_the_first_measured_repetition() {
    let data = repo().join("../shared/data/opencap/subject2");
    if !data.join("squats1_ik.mot").is_file() {
        eprintln!(
            "skipped: {} is missing (the OpenCap measurements, see docs/whole-body.md)",
            data.display()
        );
        return;
    }
    let subject: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("subject.json")).unwrap()).unwrap();
    let (stature, mass) = (
        subject["heightM"].as_f64().unwrap(),
        subject["massKg"].as_f64().unwrap(),
    );
    let storage = read_storage(&data.join("squats1_ik.mot")).unwrap();
    let (spec, _) = builtin_spec("whole_body").unwrap();
    let scaled = scale_model(&spec, stature, mass, "whole_body").unwrap();
    let model = build_model(&scaled, "whole_body").unwrap();
    let mapping = builtin_opensim_mapping(&model, stature / spec.reference_stature.unwrap())
        .unwrap()
        .unwrap();
    let postures = storage.postures(&mapping, &model).unwrap();
    let (start, bottom, end) = first_repetition(&storage);
    let q0 = &postures[start];
    let depth = postures[bottom][model.joint_index("pelvis_z").unwrap()];
    let duration = storage.time[end] - storage.time[start];
    let expected = format!(
        "stature = {stature}\nbody_mass = {mass}\n[time]\nduration = {duration:.2}\n[initial]\nq = [{}]\n[[waypoints]]\ntime = 0.5\njoints = {{ pelvis_z = {depth:.6} }}\n",
        q0.iter().map(|v| format!("{v:.6}")).collect::<Vec<_>>().join(", ")
    );

    let path = repo().join("examples/whole-body/squat.toml");
    let task: toml::Table = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let num = |v: &toml::Value| v.as_float().unwrap();
    let hint = format!("{} should say:\n{expected}", path.display());
    assert_eq!(num(&task["stature"]), stature, "{hint}");
    assert_eq!(num(&task["body_mass"]), mass, "{hint}");
    assert!(
        (num(&task["time"]["duration"]) - duration).abs() < 1e-9,
        "{hint}"
    );
    let q: Vec<f64> = task["initial"]["q"]
        .as_array()
        .unwrap()
        .iter()
        .map(num)
        .collect();
    assert_eq!(q.len(), model.dof(), "{hint}");
    for (j, (a, b)) in q.iter().zip(q0).enumerate() {
        assert!((a - b).abs() <= 1e-6, "joint {j}: {a} vs {b}\n{hint}");
    }
    let waypoints = task["waypoints"].as_array().unwrap();
    assert_eq!(waypoints.len(), 1, "only the depth is taken: {hint}");
    let w = waypoints[0].as_table().unwrap();
    assert_eq!(num(&w["time"]), 0.5, "{hint}");
    let joints = w["joints"].as_table().unwrap();
    assert_eq!(joints.len(), 1, "{hint}");
    assert!((num(&joints["pelvis_z"]) - depth).abs() <= 1e-6, "{hint}");
    // The repetition is a real squat of about 1.7 s.
    assert!(duration > 1.2 && duration < 2.2, "{duration}");
    assert!(postures[start][0] - depth > 0.2, "depth {depth}");
}
