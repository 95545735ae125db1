mod common;

use common::*;
use motus_report::plot_result;
use std::fs;
use std::path::Path;

/// The width and height an SVG states in its root element.
fn svg_size(svg: &str) -> (u32, u32) {
    let root = &svg[svg.find("<svg").unwrap()..];
    let attr = |name: &str| -> u32 {
        let start = root.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        root[start..].split('"').next().unwrap().parse().unwrap()
    };
    (attr("width"), attr("height"))
}

/// Checks every figure: non-empty SVG with text, PNG of the SVG's stated size with
/// varied pixels. Returns (stem, width, height) per figure.
fn check_figures(files: &[std::path::PathBuf]) -> Vec<(String, u32, u32)> {
    let mut out = Vec::new();
    for svg_path in files.iter().filter(|p| p.extension().unwrap() == "svg") {
        let svg = fs::read_to_string(svg_path).unwrap();
        assert!(svg.len() > 2000, "{} is nearly empty", svg_path.display());
        assert!(svg.contains("<text"), "{} has no text", svg_path.display());
        assert!(svg.trim_end().ends_with("</svg>"));
        let (w, h) = svg_size(&svg);
        let png_path = svg_path.with_extension("png");
        assert!(files.contains(&png_path));
        let (pw, ph, pixels, bpp) = decode_png(&fs::read(&png_path).unwrap());
        assert_eq!((pw, ph), (w, h), "{} size", png_path.display());
        assert!(
            distinct_colours(&pixels, bpp) > 20,
            "{} is blank",
            png_path.display()
        );
        // Mostly white background, but drawn on.
        let white = pixels
            .chunks(bpp)
            .filter(|p| p[..3] == [255, 255, 255])
            .count();
        let total = (pw * ph) as usize;
        assert!(
            white > total / 3 && white < total * 99 / 100,
            "{white} of {total} white"
        );
        out.push((
            svg_path.file_stem().unwrap().to_string_lossy().into_owned(),
            w,
            h,
        ));
    }
    out
}

fn stems(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn two_link_arm_figures() {
    let (result, model) = two_link_result(41);
    let dir = temp_dir("plots2");
    let files = plot_result(&result, &model, &dir).unwrap();
    assert_eq!(files.len(), 8);
    assert_eq!(
        stems(&dir),
        [
            "joint_angles.png",
            "joint_angles.svg",
            "joint_torques.png",
            "joint_torques.svg",
            "joint_velocities.png",
            "joint_velocities.svg",
            "motion.png",
            "motion.svg"
        ]
    );
    let figs = check_figures(&files);
    // Two joints: one column of two subplots; a planar model: one x-y view.
    assert!(
        figs.contains(&("joint_angles".into(), 900, 50 + 2 * 280)),
        "{figs:?}"
    );
    assert!(figs.contains(&("motion".into(), 760, 830)), "{figs:?}");
    let motion = fs::read_to_string(dir.join("motion.svg")).unwrap();
    assert!(motion.contains("x-y plane") && !motion.contains("Front view"));
    let torques = fs::read_to_string(dir.join("joint_torques.svg")).unwrap();
    assert!(torques.contains("shoulder (N m)") && torques.contains("elbow (N m)"));
    // The torque limits +-10 N m are drawn dashed: many short segments in the limit colour.
    assert!(
        torques.matches("#C82828").count() >= 20,
        "no dashed limit lines"
    );
    // Unlimited angles: no limit line in the angle plot.
    let angles = fs::read_to_string(dir.join("joint_angles.svg")).unwrap();
    assert!(!angles.contains("#C82828"));
}

#[test]
fn three_d_model_gets_three_views() {
    let (result, model) = tree3d_result(31);
    let dir = temp_dir("plots3d");
    let files = plot_result(&result, &model, &dir).unwrap();
    let figs = check_figures(&files);
    assert!(figs.contains(&("motion".into(), 3 * 560, 630)), "{figs:?}");
    let motion = fs::read_to_string(dir.join("motion.svg")).unwrap();
    for view in ["Front view (y-z)", "Side view (x-z)", "Top view (x-y)"] {
        assert!(motion.contains(view), "{view}");
    }
    for point in ["r_hand", "l_hand", "sternum"] {
        assert!(motion.contains(point), "{point} not labelled");
    }
    let angles = fs::read_to_string(dir.join("joint_angles.svg")).unwrap();
    assert!(angles.contains("lift (m)") && angles.contains("waist (rad)"));
}

#[test]
fn thirty_joints_are_grouped_in_a_grid() {
    let (spec, model) = chain(30);
    let n = model.dof();
    let start: Vec<f64> = (0..n).map(|j| 0.3 * (j as f64).sin()).collect();
    let end: Vec<f64> = (0..n).map(|j| -0.4 * (j as f64).cos()).collect();
    let result = result_for(&spec, motion(&model, &start, &end, 0.8, 25), "chain");
    let dir = temp_dir("plots30");
    let files = plot_result(&result, &model, &dir).unwrap();
    let figs = check_figures(&files);
    // 6 columns x 5 rows of 380 x 250 px subplots under a 50 px title.
    assert!(
        figs.contains(&("joint_torques".into(), 6 * 380, 50 + 5 * 250)),
        "{figs:?}"
    );
    let svg = fs::read_to_string(dir.join("joint_velocities.svg")).unwrap();
    for j in [0, 17, 29] {
        assert!(
            svg.contains(&format!("j{j:02} (rad/s)")),
            "title of j{j:02}"
        );
    }
}

#[test]
fn figures_are_deterministic() {
    let (result, model) = two_link_result(21);
    let (a, b) = (temp_dir("plots-a"), temp_dir("plots-b"));
    let fa = plot_result(&result, &model, &a).unwrap();
    plot_result(&result, &model, &b).unwrap();
    for f in fa {
        let name = f.file_name().unwrap();
        assert_eq!(
            fs::read(&f).unwrap(),
            fs::read(b.join(name)).unwrap(),
            "{name:?} differs"
        );
    }
}

#[test]
fn plotting_a_mismatched_result_is_an_error() {
    let (result, _) = two_link_result(5);
    let (_, other) = tree3d();
    let err = plot_result(&result, &other, temp_dir("plots-bad"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("plots-bad") && err.contains("lift"), "{err}");
    let (mut empty, model) = two_link_result(2);
    empty.trajectory = motus_report::Trajectory {
        joint_names: empty.trajectory.joint_names.clone(),
        ..Default::default()
    };
    let err = plot_result(&empty, &model, temp_dir("plots-empty"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("no samples"), "{err}");
}

#[test]
fn non_finite_values_are_left_out() {
    let (mut result, model) = two_link_result(21);
    result.trajectory.tau[5][0] = f64::NAN;
    result.trajectory.q[7][1] = f64::INFINITY;
    let dir = temp_dir("plots-nan");
    let files = plot_result(&result, &model, &dir).unwrap();
    check_figures(&files);
}

#[test]
fn a_result_on_the_ground_gets_its_forces_and_its_centre_of_pressure_drawn() {
    let (mut result, model) = solved_block();
    // The block's corners as two feet, front and back.
    let tr = &mut result.trajectory;
    let mut back = tr.contacts[0].clone();
    let mut front = back.clone();
    front.name = "front".into();
    front.points.truncate(2);
    back.name = "back".into();
    back.points.drain(..2);
    tr.contacts = vec![front, back];
    motus_report::balance::add_balance(tr, &model, &[]).unwrap();
    let dir = temp_dir("plots-ground");
    let files = plot_result(&result, &model, &dir).unwrap();
    assert_eq!(files.len(), 12);
    let figs = check_figures(&files);
    assert!(
        figs.contains(&("ground_reaction_forces".into(), 900, 50 + 3 * 300)),
        "{figs:?}"
    );
    assert!(
        figs.contains(&("center_of_pressure".into(), 760, 830)),
        "{figs:?}"
    );
    let forces = fs::read_to_string(dir.join("ground_reaction_forces.svg")).unwrap();
    for text in [
        "front (N)",
        "back (N)",
        "all contacts (N)",
        "body weight",
        "F_z",
        "sum F_z",
    ] {
        assert!(forces.contains(text), "no `{text}` in the force figure");
    }
    let cop = fs::read_to_string(dir.join("center_of_pressure.svg")).unwrap();
    for text in [
        "centre of pressure, front",
        "centre of pressure, back",
        "centre of mass (ground projection)",
        "support polygon",
        "<polygon",
    ] {
        assert!(
            cop.contains(text),
            "no `{text}` in the centre of pressure figure"
        );
    }
    // One stance over the whole motion: one support polygon.
    assert_eq!(cop.matches("<polygon").count(), 1);
}
