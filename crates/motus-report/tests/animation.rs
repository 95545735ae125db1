mod common;

use common::*;
use motus_report::write_animation_html;
use std::fs;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const DATA_OPEN: &str = "<script type=\"application/json\" id=\"motus-data\">";

fn embedded_data(html: &str) -> serde_json::Value {
    let start = html.find(DATA_OPEN).expect("no data script") + DATA_OPEN.len();
    let len = html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..start + len]).unwrap()
}

#[test]
fn page_is_self_contained_and_embeds_every_sample() {
    let (result, model) = two_link_result(41);
    let path = temp_dir("anim").join("motion.html");
    write_animation_html(&result, &model, &path).unwrap();
    let html = fs::read_to_string(&path).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    for forbidden in [
        "http://",
        "https://",
        "<script src",
        "<link",
        "@import",
        "url(",
    ] {
        assert!(
            !html.contains(forbidden),
            "the page refers to an external resource: {forbidden}"
        );
    }
    assert!(html.contains("document.title = data.title"));
    assert!(html.contains("document.body.dataset.ready = \"1\""));
    assert!(html.contains("<title>two_link_arm — examples/arm/case1.toml"));
    let data = embedded_data(&html);
    assert_eq!(data["joints"], serde_json::json!(["shoulder", "elbow"]));
    assert_eq!(data["links"], serde_json::json!([[0, 1], [1, 2]]));
    assert_eq!(data["planar"], true);
    let nodes = data["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 41);
    assert!(nodes.iter().all(|n| n.as_array().unwrap().len() == 3 * 3));
    // Last sample: the hand (node 2) at the forward-kinematics position of q.
    let q = &result.trajectory.q[40];
    let hand_x = 0.4 * q[0].cos() + 0.4 * (q[0] + q[1]).cos();
    assert!((nodes[40][6].as_f64().unwrap() - hand_x).abs() < 1e-6);
    assert_eq!(data["tau"].as_array().unwrap().len(), 41);
    // Deterministic.
    let again = temp_dir("anim-again").join("motion.html");
    write_animation_html(&result, &model, &again).unwrap();
    assert_eq!(fs::read(&again).unwrap(), html.as_bytes());
}

#[test]
fn text_in_the_page_cannot_break_out_of_its_element() {
    let (mut result, model) = two_link_result(5);
    result.task = "</script><b>bold & \"quoted\"".into();
    result.trajectory.tau[1][0] = f64::NAN;
    let path = temp_dir("anim-escape").join("motion.html");
    write_animation_html(&result, &model, &path).unwrap();
    let html = fs::read_to_string(&path).unwrap();
    assert!(!html.contains("</script><b>"));
    assert!(html.contains("&lt;/script&gt;&lt;b&gt;bold &amp; &quot;quoted&quot;"));
    let data = embedded_data(&html);
    assert!(data["title"].as_str().unwrap().contains("</script><b>bold"));
    assert!(data["tau"][1][0].is_null());
}

/// Runs `cmd`, killing it if it takes longer than `limit`.
fn run_with_limit(cmd: &mut Command, limit: Duration) -> std::process::ExitStatus {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Pixels within `tol` of `rgb` per channel.
fn count_near(pixels: &[u8], bpp: usize, rgb: [u8; 3], tol: i32) -> usize {
    pixels
        .chunks(bpp)
        .filter(|p| (0..3).all(|c| (p[c] as i32 - rgb[c] as i32).abs() <= tol))
        .count()
}

/// Renders the page with headless Chromium; returns the decoded screenshot.
fn screenshot(chromium: &Path, html: &Path, dir: &Path) -> (u32, u32, Vec<u8>, usize) {
    let shot = dir.join("shot.png");
    let profile = dir.join("profile");
    let status = run_with_limit(
        Command::new(chromium)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--hide-scrollbars",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("--screenshot={}", shot.display()))
            .args(["--window-size=1000,700", "--virtual-time-budget=3000"])
            .arg(format!("file://{}", html.display())),
        Duration::from_secs(120),
    );
    assert!(status.success(), "chromium failed: {status}");
    assert!(shot.exists(), "no screenshot");
    decode_png(&fs::read(&shot).unwrap())
}

#[test]
fn headless_chromium_draws_the_page() {
    let chromium = Path::new("/usr/bin/chromium");
    if !chromium.exists() {
        eprintln!("SKIPPED: /usr/bin/chromium is absent (apt-get install -y chromium); the page was not rendered");
        return;
    }
    for (name, (result, model)) in [
        ("anim-chromium-2d", two_link_result(41)),
        ("anim-chromium-3d", tree3d_result(31)),
    ] {
        let dir = temp_dir(name);
        let html = dir.join("motion.html");
        write_animation_html(&result, &model, &html).unwrap();
        let (w, h, pixels, bpp) = screenshot(chromium, &html, &dir);
        assert_eq!((w, h), (1000, 700));
        assert!(
            distinct_colours(&pixels, bpp) > 50,
            "{name}: the screenshot is blank"
        );
        // The links (#1f5aaa) and the points of interest (#e67814) are drawn.
        assert!(
            count_near(&pixels, bpp, [31, 90, 170], 12) > 100,
            "{name}: no links in the screenshot"
        );
        assert!(
            count_near(&pixels, bpp, [230, 120, 20], 12) > 20,
            "{name}: no point of interest in the screenshot"
        );
    }
    // On the ground: the force arrows (#c0392b) and the contact points (#2c6e2c).
    let (result, model) = solved_block();
    let dir = temp_dir("anim-chromium-ground");
    let html = dir.join("motion.html");
    write_animation_html(&result, &model, &html).unwrap();
    let (_, _, pixels, bpp) = screenshot(chromium, &html, &dir);
    assert!(
        count_near(&pixels, bpp, [192, 57, 43], 12) > 50,
        "no force arrows in the screenshot"
    );
    assert!(
        count_near(&pixels, bpp, [44, 110, 44], 12) > 20,
        "no contact points in the screenshot"
    );
}

#[test]
fn a_result_on_the_ground_embeds_the_ground_its_contact_points_and_forces() {
    let (result, model) = solved_block();
    let path = temp_dir("anim-ground").join("motion.html");
    write_animation_html(&result, &model, &path).unwrap();
    let html = fs::read_to_string(&path).unwrap();
    let data = embedded_data(&html);
    let ground = &data["ground"];
    let tr = &result.trajectory;
    assert_eq!(ground["height"], 0.0);
    assert_eq!(
        ground["points"],
        serde_json::json!(["front_right", "front_left", "back_right", "back_left"])
    );
    let (positions, forces) = (
        ground["pointPos"].as_array().unwrap(),
        ground["forces"].as_array().unwrap(),
    );
    assert_eq!(positions.len(), tr.len());
    assert_eq!(forces.len(), tr.len());
    for k in 0..tr.len() {
        // The corners on the floor (held at the evaluation points, nearly so between).
        let at = positions[k].as_array().unwrap();
        assert_eq!(at.len(), 12);
        assert!((0..4).all(|p| at[3 * p + 2].as_f64().unwrap().abs() < 2e-3));
        let f = forces[k].as_array().unwrap();
        for (i, v) in f.iter().enumerate() {
            assert!((v.as_f64().unwrap() - tr.forces[k][i]).abs() <= 1e-6);
        }
        let cop = ground["cop"][k].as_array().unwrap();
        assert_eq!(cop.len(), 2);
        assert!((cop[0].as_f64().unwrap() - tr.center_of_pressure[k][0].unwrap()).abs() <= 1e-6);
    }
    assert_eq!(ground["com"].as_array().unwrap().len(), tr.len());
    assert!(html.contains("function drawGround"));
    // Without contacts there is no ground data.
    let (plain, model) = two_link_result(11);
    let path = temp_dir("anim-no-ground").join("motion.html");
    write_animation_html(&plain, &model, &path).unwrap();
    let data = embedded_data(&fs::read_to_string(&path).unwrap());
    assert!(data.get("ground").is_none());
}
