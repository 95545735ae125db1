//! `compare_motion`: a predicted motion against a measured OpenSim motion. A measurement
//! compared with a result built from itself gives RMSE 0 and r 1; known offsets and
//! scales give their exact RMSE and r; the time normalization does not depend on how the
//! measurement is sampled or where its clock starts; the storage reader rejects what an
//! OpenSim storage file must not be. The OpenCap squat (../shared/data/opencap) is used
//! when it is there.

mod common;

use common::{result_for, two_link_result};
use motus_model::builtin::builtin_spec;
use motus_model::file::{build_model, scale_model, ModelSpec};
use motus_model::mapping::builtin_opensim_mapping;
use motus_model::{JointKind, Model, OpenSimMapping};
use motus_report::compare_motion::{
    compare_motion, parse_storage, pearson, read_storage, result_mapping, rmse, MotionComparison,
    StorageFile,
};
use motus_report::{read_result_dir, write_result_dir, ResultFile, Trajectory};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// The whole-body model (scaled to a stature and mass when given) and its mapping.
fn whole_body(scale: Option<(f64, f64)>) -> (ModelSpec, Model, OpenSimMapping) {
    let (mut spec, _) = builtin_spec("whole_body").unwrap();
    let h0 = spec.reference_stature.unwrap();
    let mut length_scale = 1.0;
    if let Some((h, m)) = scale {
        spec = scale_model(&spec, h, m, "whole_body").unwrap();
        length_scale = h / h0;
    }
    let model = build_model(&spec, "whole_body").unwrap();
    let mapping = builtin_opensim_mapping(&model, length_scale)
        .unwrap()
        .unwrap();
    (spec, model, mapping)
}

/// A smooth made-up value of OpenSim coordinate k at time t: rad for rotations, m for
/// translations (the pelvis near its standing height).
fn coordinate(k: usize, prismatic: bool, name: &str, t: f64) -> f64 {
    let phase = 0.7 * k as f64;
    let wave = (2.0 * PI * 0.7 * t + phase).sin();
    match (prismatic, name) {
        (true, "pelvis_ty") => 0.95 + 0.04 * wave,
        (true, _) => 0.1 * k as f64 / 33.0 + 0.03 * wave,
        (false, _) => 0.05 * (k as f64 / 11.0 - 1.0) + 0.2 * wave,
    }
}

/// The text of an OpenSim storage file of the made-up motion at `times`, with one
/// column that no mapping uses; rotations in degrees when `in_degrees`. `clock` maps
/// the motion's time to the file's time column.
fn storage_text(
    mapping: &OpenSimMapping,
    model: &Model,
    times: &[f64],
    in_degrees: bool,
    clock: impl Fn(f64) -> f64,
) -> String {
    let yes = if in_degrees { "yes" } else { "no" };
    let mut out = format!(
        "Coordinates\nversion=1\nnRows={}\nnColumns={}\ninDegrees={yes}\n\nUnits are S.I. units\n\nendheader\ntime",
        times.len(),
        mapping.coordinates.len() + 2
    );
    for c in &mapping.coordinates {
        out.push('\t');
        out.push_str(&c.opensim);
    }
    out.push_str("\tunmapped_coordinate\n");
    for &t in times {
        out.push_str(&format!("{}", clock(t)));
        for (k, c) in mapping.coordinates.iter().enumerate() {
            let prismatic = model.joints[c.joint].kind == JointKind::Prismatic;
            let v = coordinate(k, prismatic, &c.opensim, t);
            let v = if in_degrees && !prismatic {
                v.to_degrees()
            } else {
                v
            };
            out.push_str(&format!("\t{v}"));
        }
        out.push_str("\t12.5\n");
    }
    out
}

/// The made-up motion's OpenSim coordinates at time t, rad and m.
fn coordinates_at(mapping: &OpenSimMapping, model: &Model, t: f64) -> Vec<f64> {
    (mapping.coordinates.iter().enumerate())
        .map(|(k, c)| {
            let prismatic = model.joints[c.joint].kind == JointKind::Prismatic;
            coordinate(k, prismatic, &c.opensim, t)
        })
        .collect()
}

fn frames(t0: f64, rate: f64, count: usize) -> Vec<f64> {
    (0..count).map(|i| t0 + i as f64 / rate).collect()
}

/// A result whose motion is `q(t)` at `times` (from 0), of the model `spec`.
fn result_of(spec: &ModelSpec, model: &Model, times: &[f64], q: &[Vec<f64>]) -> ResultFile {
    let zeros = vec![vec![0.0; model.dof()]; times.len()];
    let traj = Trajectory {
        joint_names: model.joints.iter().map(|j| j.name.clone()).collect(),
        time: times.to_vec(),
        q: q.to_vec(),
        qd: zeros.clone(),
        qdd: zeros.clone(),
        tau: zeros,
        ..Default::default()
    };
    result_for(spec, traj, "measured")
}

/// A result built from the frames `range` of a measured motion, its clock starting at 0.
fn result_from_frames(
    spec: &ModelSpec,
    model: &Model,
    mapping: &OpenSimMapping,
    storage: &StorageFile,
    range: std::ops::RangeInclusive<usize>,
) -> ResultFile {
    let postures = storage.postures(mapping, model).unwrap();
    let t0 = storage.time[*range.start()];
    let times: Vec<f64> = range.clone().map(|i| storage.time[i] - t0).collect();
    let q: Vec<Vec<f64>> = range.map(|i| postures[i].clone()).collect();
    result_of(spec, model, &times, &q)
}

fn compare(
    result: &ResultFile,
    model: &Model,
    mapping: &OpenSimMapping,
    storage: &StorageFile,
    window: (f64, f64),
) -> MotionComparison {
    compare_motion(
        result,
        model,
        mapping,
        storage,
        Some(window.0),
        Some(window.1),
        Path::new("result.json"),
    )
    .unwrap()
}

#[test]
fn a_measurement_against_a_result_made_from_it_gives_rmse_zero_and_r_one() {
    let (spec, model, mapping) = whole_body(None);
    // In degrees, so that the reader's conversion is part of what is checked.
    let text = storage_text(&mapping, &model, &frames(0.0, 100.0, 201), true, |t| t);
    let storage = parse_storage(text.as_bytes(), "made-up.mot").unwrap();
    assert!(storage.in_degrees);
    let result = result_from_frames(&spec, &model, &mapping, &storage, 50..=150);
    let c = compare(&result, &model, &mapping, &storage, (0.5, 1.5));
    assert_eq!(c.joints.len(), mapping.coordinates.len());
    for j in &c.joints {
        assert!(j.rmse < 1e-9, "{}: RMSE {}", j.joint, j.rmse);
        let r = j.r.unwrap_or_else(|| panic!("{}: r undefined", j.joint));
        assert!(r > 1.0 - 1e-12, "{}: r = {r}", j.joint);
    }
    // The units: rotations in degrees, translations in metres, both the mapped motion.
    let knee = c.joint("r_knee_flexion").unwrap();
    let k = mapping
        .coordinates
        .iter()
        .position(|m| m.opensim == "knee_angle_r");
    let want = coordinate(k.unwrap(), false, "knee_angle_r", 1.0).to_degrees();
    assert!(
        (knee.measured[50] - want).abs() < 1e-9,
        "{} vs {want}",
        knee.measured[50]
    );
    assert_eq!(c.joint("pelvis_z").unwrap().unit.as_str(), "m");
}

#[test]
fn known_offsets_and_scales_give_their_exact_rmse_and_r() {
    let (spec, model, mapping) = whole_body(None);
    let text = storage_text(&mapping, &model, &frames(0.0, 100.0, 121), false, |t| t);
    let storage = parse_storage(text.as_bytes(), "made-up.mot").unwrap();
    let mut result = result_from_frames(&spec, &model, &mapping, &storage, 0..=120);
    let knee = model.joint_index("r_knee_flexion").unwrap();
    let lumbar = model.joint_index("lumbar_extension").unwrap();
    let hip = model.joint_index("r_hip_flexion").unwrap();
    for q in &mut result.trajectory.q {
        q[knee] += 3f64.to_radians();
        q[lumbar] *= 1.5;
        q[hip] = -q[hip];
    }
    let c = compare(&result, &model, &mapping, &storage, (0.0, 1.2));
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let knee = c.joint("r_knee_flexion").unwrap();
    assert!((knee.rmse - 3.0).abs() < 1e-9, "knee RMSE {}", knee.rmse);
    assert!(knee.r.unwrap() > 1.0 - 1e-12);
    let lumbar = c.joint("lumbar_extension").unwrap();
    let want = 0.5 * rms(&lumbar.measured);
    assert!(
        (lumbar.rmse - want).abs() < 1e-9 * want,
        "{} vs {want}",
        lumbar.rmse
    );
    assert!(lumbar.r.unwrap() > 1.0 - 1e-12);
    let hip = c.joint("r_hip_flexion").unwrap();
    let want = 2.0 * rms(&hip.measured);
    assert!(
        (hip.rmse - want).abs() < 1e-9 * want,
        "{} vs {want}",
        hip.rmse
    );
    assert!(hip.r.unwrap() < -1.0 + 1e-12);
    // The other joints are untouched.
    assert!(c.joint("l_knee_flexion").unwrap().rmse < 1e-9);
}

#[test]
fn the_time_normalization_does_not_depend_on_the_sampling_or_the_clock() {
    let (spec, model, mapping) = whole_body(None);
    // A prediction of 2.4 s that is the measured window [0.5, 1.5] s slowed down,
    // sampled at 61 points that fall between the measured frames.
    let t_final = 2.4;
    let times = frames(0.0, 60.0 / t_final, 61);
    let q: Vec<Vec<f64>> = times
        .iter()
        .map(|&t| mapping.to_motus(&model, &coordinates_at(&mapping, &model, 0.5 + t / t_final)))
        .collect();
    let result = result_of(&spec, &model, &times, &q);
    let at = |rate: f64, clock: &dyn Fn(f64) -> f64| {
        let text = storage_text(
            &mapping,
            &model,
            &frames(0.0, rate, (2.0 * rate) as usize + 1),
            false,
            clock,
        );
        parse_storage(text.as_bytes(), "made-up.mot").unwrap()
    };
    let worst = |c: &MotionComparison| {
        c.joints
            .iter()
            .filter(|j| j.unit.as_str() == "deg")
            .map(|j| j.rmse)
            .fold(0.0, f64::max)
    };
    // Linear interpolation between frames h apart errs by at most h^2/8 max|f''|:
    // 0.2 (2 pi 0.7)^2 h^2 / 8 rad, 2.8e-3 deg at 100 Hz and 2.8e-5 deg at 1000 Hz.
    let c100 = compare(&result, &model, &mapping, &at(100.0, &|t| t), (0.5, 1.5));
    let c1000 = compare(&result, &model, &mapping, &at(1000.0, &|t| t), (0.5, 1.5));
    assert!(worst(&c100) < 3e-3, "100 Hz: {}", worst(&c100));
    assert!(worst(&c1000) < 3e-5, "1000 Hz: {}", worst(&c1000));
    assert!(
        worst(&c1000) < 0.05 * worst(&c100),
        "finer frames, smaller error"
    );
    for j in &c1000.joints {
        assert!(j.r.unwrap() > 1.0 - 1e-9, "{}: r = {:?}", j.joint, j.r);
    }
    // The same frames on another clock (starting at 10 s, running twice as fast) with
    // the window on that clock: the same comparison.
    let shifted = compare(
        &result,
        &model,
        &mapping,
        &at(100.0, &|t| 10.0 + 2.0 * t),
        (11.0, 13.0),
    );
    for (a, b) in c100.joints.iter().zip(&shifted.joints) {
        assert!(
            (a.rmse - b.rmse).abs() < 1e-9,
            "{}: {} vs {}",
            a.joint,
            a.rmse,
            b.rmse
        );
    }
    // A window of the wrong length is not a small error: the check has teeth.
    let wrong = compare(&result, &model, &mapping, &at(100.0, &|t| t), (0.5, 1.7));
    assert!(
        worst(&wrong) > 1.0,
        "a wrong window gives {} deg",
        worst(&wrong)
    );
}

#[test]
fn rmse_and_pearson_against_hand_computed_values() {
    assert!((rmse(&[1.0, 2.0, 3.0], &[1.0, 2.0, 5.0]) - (4.0f64 / 3.0).sqrt()).abs() < 1e-15);
    // dx = (-1, 0, 1), dy = (-7/3, -1/3, 8/3): r = 5 / sqrt(2 * 114 / 9).
    let r = pearson(&[1.0, 2.0, 3.0], &[2.0, 4.0, 7.0]).unwrap();
    assert!(
        (r - 5.0 / (2.0f64 * 114.0 / 9.0).sqrt()).abs() < 1e-15,
        "{r}"
    );
    assert_eq!(pearson(&[1.0, 2.0, 3.0], &[4.0, 4.0, 4.0]), None);
    assert_eq!(pearson(&[0.3; 5], &[1.0, 2.0, 3.0, 4.0, 5.0]), None);
}

fn parse_err(text: &str) -> String {
    parse_storage(text.as_bytes(), "x.mot").unwrap_err()
}

#[test]
fn storage_files_that_are_not_valid_are_rejected_with_their_line() {
    let ok = "Coordinates\ninDegrees=no\nendheader\ntime\ta\tb\n0\t1\t2\n0.01\t1\t2\n";
    let s = parse_storage(ok.as_bytes(), "x.mot").unwrap();
    assert_eq!(
        (s.time.len(), s.columns.clone()),
        (2, vec!["a".to_string(), "b".to_string()])
    );
    assert!(parse_err("Coordinates\nendheader\ntime\ta\n0\t1\n1\t1\n")
        .contains("no `inDegrees=yes` or `inDegrees=no` line"));
    assert!(parse_err("inDegrees=maybe\nendheader\ntime\ta\n")
        .contains("line 1: `inDegrees` must be `yes` or `no`"));
    assert!(parse_err("inDegrees=no\ntime\ta\n0\t1\n").contains("no `endheader` line"));
    let e = parse_err("inDegrees=no\nendheader\ntime\ta\n0\t1\n0.02\t1\n0.01\t1\n");
    assert!(
        e.contains("line 6: time 0.01 s does not come after 0.02 s (line 5)"),
        "{e}"
    );
    let e = parse_err("inDegrees=no\nendheader\ntime\ta\n0\t1\n0\t2\n");
    assert!(
        e.contains("line 5: time 0 s does not come after 0 s"),
        "{e}"
    );
    assert!(parse_err("inDegrees=no\nendheader\ntime\ta\n0\t1\n1\n")
        .contains("line 5: 1 values, but the header has 2 columns"));
    assert!(parse_err("inDegrees=no\nendheader\ntime\ta\n0\tx\n1\t2\n")
        .contains("line 4: `a` is `x`, not a number"));
    assert!(
        parse_err("inDegrees=no\nendheader\ntime\ta\n0\tnan\n1\t2\n")
            .contains("line 4: `a` is NaN")
    );
    assert!(parse_err("inDegrees=no\nendheader\nt\ta\n0\t1\n")
        .contains("line 3: the first column must be `time`"));
    assert!(parse_err("inDegrees=no\nendheader\ntime\ta\ta\n0\t1\t1\n")
        .contains("line 3: column `a` appears twice"));
    assert!(parse_err("inDegrees=no\nendheader\ntime\ta\n0\t1\n").contains("1 frame(s)"));
}

#[test]
fn a_missing_coordinate_a_window_outside_the_data_and_another_model_are_errors() {
    let (spec, model, mapping) = whole_body(None);
    let text = storage_text(&mapping, &model, &frames(0.0, 100.0, 11), false, |t| t);
    let storage = parse_storage(text.as_bytes(), "made-up.mot").unwrap();
    let result = result_from_frames(&spec, &model, &mapping, &storage, 0..=10);
    let err = |s: &StorageFile, from: Option<f64>, to: Option<f64>| {
        compare_motion(
            &result,
            &model,
            &mapping,
            s,
            from,
            to,
            Path::new("r/result.json"),
        )
        .unwrap_err()
        .to_string()
    };
    let e = err(&storage, Some(-0.5), None);
    assert!(
        e.starts_with(
            "made-up.mot: --from -0.5 s is outside the measured motion's time range [0, 0.1] s"
        ),
        "{e}"
    );
    let e = err(&storage, None, Some(0.2));
    assert!(e.contains("--to 0.2 s is outside"), "{e}");
    let e = err(&storage, Some(0.05), Some(0.05));
    assert!(e.contains("is empty: --to must come after --from"), "{e}");
    let mut lacking = storage.clone();
    let k = lacking
        .columns
        .iter()
        .position(|c| c == "knee_angle_l")
        .unwrap();
    lacking.columns[k] = "knee_l".into();
    let e = err(&lacking, None, None);
    assert!(
        e.contains("made-up.mot: no column for the mapped OpenSim coordinate(s) knee_angle_l"),
        "{e}"
    );

    let (arm, arm_model) = two_link_result(5);
    let e = result_mapping(&arm, &arm_model, None, Path::new("arm/result.json"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("arm/result.json: the result is of model `two_link_arm`, which has no shipped OpenSim mapping"), "{e}");
}

/// The OpenCap measurements, when the shared data is there.
fn opencap() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/opencap");
    if dir.join("subject2/squats1_ik.mot").is_file() {
        Some(dir)
    } else {
        eprintln!(
            "skipped: {} is missing (the OpenCap measurements, see docs/whole-body.md)",
            dir.display()
        );
        None
    }
}

#[test]
fn the_opencap_squat_against_itself_on_the_scaled_subject() {
    let Some(dir) = opencap() else { return };
    let storage = read_storage(&dir.join("subject2/squats1_ik.mot")).unwrap();
    assert!(!storage.in_degrees);
    assert_eq!(storage.time.len(), 801);
    let (spec, model, _) = whole_body(Some((1.96, 78.2)));
    // The mapping as the command line finds it for a result of the scaled model.
    let probe = result_of(&spec, &model, &[0.0, 1.0], &vec![vec![0.0; model.dof()]; 2]);
    let mapping = result_mapping(&probe, &model, None, Path::new("result.json")).unwrap();
    // A result that does not state its stature (what a solve writes) is scaled by its
    // lengths: the same mapping.
    let mut unstated = probe.clone();
    unstated.model.reference_stature = None;
    unstated.model.reference_mass = None;
    let by_lengths = result_mapping(&unstated, &model, None, Path::new("result.json")).unwrap();
    for (a, b) in mapping.coordinates.iter().zip(&by_lengths.coordinates) {
        assert!(
            (a.offset - b.offset).abs() < 1e-12,
            "{}: {} vs {}",
            a.opensim,
            a.offset,
            b.offset
        );
    }
    let result = result_from_frames(&spec, &model, &mapping, &storage, 0..=170);
    let c = compare(&result, &model, &mapping, &storage, (0.0, 1.7));
    assert_eq!(c.joints.len(), 33);
    for j in &c.joints {
        assert!(j.rmse < 1e-9, "{}: {}", j.joint, j.rmse);
    }
    // The squat is in the data: in the first repetition the pelvis frame (whose origin
    // lies below and behind OpenSim's pelvis origin, which drops 0.35 m as the pelvis
    // tilts 47 deg forward) goes down about 0.27 m and the knee bends past 75 deg.
    let pelvis = c.joint("pelvis_z").unwrap();
    let drop = pelvis.measured[0]
        - pelvis
            .measured
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
    assert!(drop > 0.2 && drop < 0.35, "pelvis drop {drop} m");
    let knee = c.joint("r_knee_flexion").unwrap();
    assert!(knee.measured.iter().copied().fold(0.0, f64::max) > 75.0);
}

// ---- the fixtures of tests/bad-inputs/ (compare-motion cases)

fn bad_inputs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-inputs")
}

/// The valid files the compare-motion bad-input cases use, made here so that they stay
/// what this code reads: a short made-up measurement and the whole-body result made
/// from it, and a result of the two-link arm. `MOTUS_WRITE_FIXTURES=1` rewrites them.
#[test]
fn the_compare_motion_fixtures_of_the_bad_inputs_are_current() {
    let (spec, model, mapping) = whole_body(None);
    let text = storage_text(&mapping, &model, &frames(0.0, 100.0, 11), false, |t| t);
    let storage = parse_storage(text.as_bytes(), "m.mot").unwrap();
    let result = result_from_frames(&spec, &model, &mapping, &storage, 0..=10);
    let (arm, _) = two_link_result(3);
    let dir = bad_inputs();
    let mot = dir.join("compare-motion-measured.mot");
    let results = [
        ("compare-motion-result", &result),
        ("compare-motion-arm-result", &arm),
    ];
    if std::env::var_os("MOTUS_WRITE_FIXTURES").is_some() {
        std::fs::write(&mot, &text).unwrap();
        for (name, r) in results {
            write_result_dir(dir.join(name), r).unwrap();
        }
    }
    assert_eq!(
        std::fs::read_to_string(&mot).unwrap(),
        text,
        "{} is stale: run this test with MOTUS_WRITE_FIXTURES=1",
        mot.display()
    );
    for (name, r) in results {
        let mut stored = read_result_dir(dir.join(name)).unwrap();
        stored.trajectory_csv_checksum = None;
        assert_eq!(
            &stored, r,
            "{name} is stale: run this test with MOTUS_WRITE_FIXTURES=1"
        );
    }
}

#[test]
fn the_figure_overlays_the_measured_curve_on_the_predicted_one() {
    let (spec, model, mapping) = whole_body(None);
    let text = storage_text(&mapping, &model, &frames(0.0, 100.0, 21), false, |t| t);
    let storage = parse_storage(text.as_bytes(), "made-up.mot").unwrap();
    let result = result_from_frames(&spec, &model, &mapping, &storage, 0..=20);
    let c = compare(&result, &model, &mapping, &storage, (0.0, 0.2));
    let path = common::temp_dir("compare-motion-figure").join("overlay.svg");
    c.write_svg(&path, "result", "made-up.mot").unwrap();
    let svg = std::fs::read_to_string(&path).unwrap().to_ascii_uppercase();
    // The prediction in the figures' blue, the measurement in orange, a panel per joint.
    assert!(svg.contains("#1F5AAA") && svg.contains("#E67814"));
    let titles = [
        "R_KNEE_FLEXION (DEG)",
        "PELVIS_Z (M)",
        "LUMBAR_EXTENSION (DEG)",
    ];
    for t in titles {
        assert!(svg.contains(t), "no panel {t}");
    }
}
