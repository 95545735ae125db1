//! The balance quantities of a result (crate::balance): the centre of pressure against
//! the force-plate formula's special cases, the support polygon, and a solved block on
//! the ground whose result carries per-contact forces, centres of pressure inside the
//! support polygon, its centre of mass and its velocity, written and read back; the
//! L5/S1 moment of the whole body; an undefined centre of pressure as null / empty.

mod common;

use common::{solved_block, temp_dir};
use motus_model::dynamics::{center_of_mass, forward_kinematics, inverse_dynamics, point_jacobian};
use motus_model::{builtin, Data};
use motus_report::balance::{add_balance, center_of_pressure, support_polygon, COP_MIN_FORCE};
use motus_report::{read_result_dir, write_result_dir};

#[test]
fn the_center_of_pressure_of_points_on_the_plane_is_their_force_weighted_mean() {
    let points = [[0.0, 0.0, 0.1], [0.2, 0.0, 0.1], [0.0, 0.1, 0.1]];
    // Tangential forces do not move it while the points are on the plane.
    let forces = [[5.0, -3.0, 100.0], [-2.0, 1.0, 300.0], [0.0, 4.0, 100.0]];
    let cop = center_of_pressure(&points, &forces, 0.1, 1.0).unwrap();
    assert!((cop[0] - 0.2 * 300.0 / 500.0).abs() < 1e-15, "{cop:?}");
    assert!((cop[1] - 0.1 * 100.0 / 500.0).abs() < 1e-15, "{cop:?}");
    // A point 0.05 m above the plane pushed sideways: the line of action meets the
    // plane 0.05 * Fx / Fz behind it.
    let cop = center_of_pressure(&[[0.3, 0.4, 0.05]], &[[10.0, -20.0, 100.0]], 0.0, 1.0).unwrap();
    assert!((cop[0] - (0.3 - 0.05 * 0.1)).abs() < 1e-15, "{cop:?}");
    assert!((cop[1] - (0.4 + 0.05 * 0.2)).abs() < 1e-15, "{cop:?}");
    // Undefined at or below the threshold.
    assert_eq!(
        center_of_pressure(&points, &[[0.0, 0.0, 0.3]; 3], 0.1, 1.0),
        None
    );
    assert!(center_of_pressure(&points, &[[0.0, 0.0, 0.34]; 3], 0.1, 1.0).is_some());
}

#[test]
fn the_support_polygon_is_the_convex_hull_counter_clockwise() {
    let hull = support_polygon(&[
        [0.0, 0.0],
        [1.0, 0.0],
        [0.5, 0.5],
        [1.0, 1.0],
        [0.5, 0.0],
        [0.0, 1.0],
        [1.0, 1.0],
    ]);
    assert_eq!(hull, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    assert_eq!(support_polygon(&[[1.0, 2.0], [1.0, 2.0]]), vec![[1.0, 2.0]]);
}

/// Whether `p` lies in the convex polygon `hull` (counter-clockwise), to `tol` m.
fn inside(hull: &[[f64; 2]], p: [f64; 2], tol: f64) -> bool {
    (0..hull.len()).all(|i| {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let cross = ex * (p[1] - a[1]) - ey * (p[0] - a[0]);
        cross >= -tol * (ex * ex + ey * ey).sqrt()
    })
}

#[test]
fn a_solved_result_carries_forces_per_contact_centres_of_pressure_and_the_centre_of_mass() {
    let (result, model) = solved_block();
    let tr = &result.trajectory;
    assert_eq!(tr.contacts.len(), 1);
    assert_eq!(tr.contacts[0].name, "block");
    assert_eq!(tr.contacts[0].points, tr.contact_points);
    assert_eq!(tr.contacts[0].phases, vec![[0.0, 1.0]]);
    assert_eq!(tr.ground_height, Some(0.0));
    assert!(tr.l5_s1_joints.is_empty() && tr.l5_s1_moment.is_empty());
    let weight = model.total_mass() * 9.81;
    let mut data = Data::<f64>::new(&model);
    let n = model.dof();
    let mut jacobian = vec![0.0; 3 * n];
    for i in 0..tr.len() {
        // The contact's force is the sum of its points'.
        for a in 0..3 {
            let sum: f64 = (0..4).map(|p| tr.forces[i][3 * p + a]).sum();
            assert!((tr.contact_forces[i][a] - sum).abs() <= 1e-12 * weight);
        }
        // The centre of mass, and its velocity as sum m_i J_i qd / m.
        forward_kinematics(&model, &mut data, &tr.q[i]);
        let com = center_of_mass(&model, &data).0;
        let mut velocity = [0.0; 3];
        for (j, link) in model.links.iter().enumerate() {
            point_jacobian(&model, &data, j, &link.com, &mut jacobian);
            for a in 0..3 {
                let v: f64 = (0..n).map(|k| jacobian[a * n + k] * tr.qd[i][k]).sum();
                velocity[a] += link.mass * v / model.total_mass();
            }
        }
        for a in 0..3 {
            assert!((tr.center_of_mass[i][a] - com[a]).abs() < 1e-14);
            assert!((tr.center_of_mass_velocity[i][a] - velocity[a]).abs() < 1e-12);
        }
        // The block stands on its four corners the whole time: its centre of pressure
        // (one contact, so also the combined one) is inside their hull.
        let corners: Vec<[f64; 2]> = (tr.contact_points.iter())
            .map(|name| {
                let p = &model.points[model.point_index(name).unwrap()];
                let x = motus_model::dynamics::point_position(&data, p.link, &p.position).0;
                [x[0], x[1]]
            })
            .collect();
        let hull = support_polygon(&corners);
        assert_eq!(hull.len(), 4);
        let cop = [
            tr.center_of_pressure[i][0].unwrap(),
            tr.center_of_pressure[i][1].unwrap(),
        ];
        assert!(inside(&hull, cop, 1e-9), "{cop:?} outside {hull:?}");
        assert_eq!(tr.contact_centers_of_pressure[i], tr.center_of_pressure[i]);
    }
    // Written and read back, the same; the CSV has the columns.
    let dir = temp_dir("balance-roundtrip");
    write_result_dir(&dir, &result).unwrap();
    let mut back = read_result_dir(&dir).unwrap();
    back.trajectory_csv_checksum = None;
    assert_eq!(back, result);
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for column in [
        "grf_x_block",
        "grf_z_block",
        "cop_x_block",
        "cop_y_block",
        "cop_x",
        "cop_y",
        "com_x",
        "com_z",
        "com_vx",
        "com_vz",
    ] {
        assert!(header.contains(&column), "no column {column}: {header:?}");
    }
    let mut reader = csv::Reader::from_reader(csv.as_bytes());
    let z = header.iter().position(|h| *h == "grf_z_block").unwrap();
    for (i, row) in reader.records().enumerate() {
        let row = row.unwrap();
        assert_eq!(row.len(), header.len());
        assert_eq!(row[z].parse::<f64>().unwrap(), tr.contact_forces[i][2]);
    }
}

#[test]
fn an_undefined_center_of_pressure_is_null_in_json_and_empty_in_csv() {
    let (mut result, model) = solved_block();
    let tr = &mut result.trajectory;
    let weight = model.total_mass() * 9.81;
    // The corners barely touch at sample 3: their vertical forces sum to the threshold.
    for p in 0..4 {
        tr.forces[3][3 * p..3 * p + 3].copy_from_slice(&[0.0, 0.0, 0.25 * COP_MIN_FORCE * weight]);
    }
    add_balance(tr, &model, &[]).unwrap();
    assert_eq!(tr.center_of_pressure[3], vec![None, None]);
    assert_eq!(tr.contact_centers_of_pressure[3], vec![None, None]);
    assert!(tr.center_of_pressure[4][0].is_some());
    let dir = temp_dir("balance-null");
    write_result_dir(&dir, &result).unwrap();
    let json = std::fs::read_to_string(dir.join("result.json")).unwrap();
    assert!(json.contains("[null, null]"), "no null centre of pressure");
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let row = csv.lines().nth(4).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let cop = header.iter().position(|h| *h == "cop_x").unwrap();
    assert_eq!(row.split(',').nth(cop), Some(""));
    let mut back = read_result_dir(&dir).unwrap();
    back.trajectory_csv_checksum = None;
    assert_eq!(back, result);
}

#[test]
fn the_l5_s1_moment_is_the_lumbar_joints_forces_about_axes_through_l5_s1() {
    let model = builtin("whole_body").unwrap();
    let n = model.dof();
    let mut traj = common::motion(&model, &vec![0.0; n], &model.q_natural(), 1.0, 5);
    // A static flexed posture last: trunk 0.5 rad forward.
    let flexion = model.joint_index("lumbar_extension").unwrap();
    let mut bent = vec![0.0; n];
    bent[flexion] = -0.5;
    traj.q[4] = bent;
    traj.qd[4] = vec![0.0; n];
    traj.qdd[4] = vec![0.0; n];
    add_balance(&mut traj, &model, &[]).unwrap();
    assert_eq!(
        traj.l5_s1_joints,
        vec!["lumbar_extension", "lumbar_bending", "lumbar_rotation"]
    );
    let mut data = Data::<f64>::new(&model);
    for k in 0..5 {
        let tau = inverse_dynamics(
            &model,
            &mut data,
            &traj.q[k],
            &traj.qd[k],
            &traj.qdd[k],
            &[],
        )
        .to_vec();
        // Bending and axial rotation turn about axes through L5/S1: the moment along
        // them is the joint's generalized force (Newton-Euler on the trunk against RNEA).
        for (i, name) in traj.l5_s1_joints.iter().enumerate().skip(1) {
            let want = tau[model.joint_index(name).unwrap()];
            let got = traj.l5_s1_moment[k][i];
            assert!(
                (got - want).abs() < 1e-9 * want.abs().max(1.0),
                "{name} at {k}: {got} vs {want}"
            );
        }
    }
    // Extension turns about the hip axis, 0.100 m below L5/S1: standing still, its
    // generalized force carries the trunk's weight on that lever too.
    let above: f64 = (0..n)
        .filter(|&j| model.supports(flexion, j))
        .map(|j| model.links[j].mass)
        .sum();
    let tau = inverse_dynamics(
        &model,
        &mut data,
        &traj.q[4],
        &traj.qd[4],
        &traj.qdd[4],
        &[],
    )
    .to_vec();
    let lever = 0.1 * 0.5f64.sin() * above * 9.81;
    let got = traj.l5_s1_moment[4][0];
    assert!(
        (tau[flexion] - got - lever).abs() < 1e-9 * lever,
        "{} - {got} vs {lever}",
        tau[flexion]
    );
    assert!(lever > 10.0);
    // No contacts, no contact arrays; the centre of mass is there.
    assert!(traj.contact_forces.is_empty() && traj.center_of_pressure.is_empty());
    assert_eq!(traj.center_of_mass.len(), 5);
}
