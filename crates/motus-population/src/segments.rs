//! How a built-in model's geometry maps onto the body measures of [`crate::ansur`]:
//! for each measure, the two model landmarks whose distance (or height difference) it
//! is, and the DH offsets, links and points that scale with it. Everything not listed
//! scales with stature, as in `motus_model::file::scale_model`.

/// Which length of a joint scales.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// The DH length `a`.
    A,
    /// The DH offset `d0`.
    D0,
    /// The link: centre of mass, inertia, collision shapes and the points on it.
    Link,
}

/// How a measure is read off the model at q = 0 (world frame, +x forward, +z up).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extent {
    Distance,
    /// z(to) - z(from)
    Vertical,
    /// x(to) - x(from)
    Forward,
}

/// A model landmark: a named point, the origin of a joint's frame (`joint:NAME`, the
/// frame the joint produces), or the world origin (`joint:base`).
pub type Landmark = &'static str;

#[derive(Debug, Clone, PartialEq)]
pub struct MeasureGeometry {
    pub measure: &'static str,
    pub from: Landmark,
    pub to: Landmark,
    pub extent: Extent,
}

/// The map of one built-in model.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentMap {
    pub measures: Vec<MeasureGeometry>,
    /// (joint, part, measure)
    pub parts: Vec<(String, Part, &'static str)>,
    /// Points that rest on the floor z = 0 at q = 0, and the prismatic joint whose `d0`
    /// keeps them there (whole body).
    pub floor: Option<(Vec<&'static str>, &'static str)>,
    /// (massive link, de Leva segment)
    pub segments: Vec<(String, Segment)>,
}

/// De Leva's (1996) segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Segment {
    Head,
    UpperTrunk,
    MiddleTrunk,
    LowerTrunk,
    UpperArm,
    Forearm,
    Hand,
    Thigh,
    Shank,
    Foot,
}

impl Segment {
    /// Mass in % of body mass, de Leva (1996) Table 4: (male, female). The female
    /// column adds up to 99.99 and is used as given times 100 / 99.99.
    pub fn mass_percent(self) -> (f64, f64) {
        match self {
            Segment::Head => (6.94, 6.68),
            Segment::UpperTrunk => (15.96, 15.45),
            Segment::MiddleTrunk => (16.33, 14.65),
            Segment::LowerTrunk => (11.17, 12.47),
            Segment::UpperArm => (2.71, 2.55),
            Segment::Forearm => (1.62, 1.38),
            Segment::Hand => (0.61, 0.56),
            Segment::Thigh => (14.16, 14.78),
            Segment::Shank => (4.33, 4.81),
            Segment::Foot => (1.37, 1.29),
        }
    }

    /// Mass fraction for a sex (female normalized to a whole body of 100 %).
    pub fn mass_fraction(self, sex: crate::ansur::Sex) -> f64 {
        let (m, f) = self.mass_percent();
        match sex {
            crate::ansur::Sex::Male => m / 100.0,
            crate::ansur::Sex::Female => f / 99.99,
        }
    }
}

fn sides(list: &[(&str, Part, &'static str)]) -> Vec<(String, Part, &'static str)> {
    let mut out = Vec::new();
    for &(name, part, measure) in list {
        if name.contains("{s}") {
            for s in ["r", "l"] {
                out.push((name.replace("{s}", s), part, measure));
            }
        } else {
            out.push((name.to_string(), part, measure));
        }
    }
    out
}

fn arm_measures() -> Vec<MeasureGeometry> {
    use Extent::*;
    let m = |measure, from, to, extent| MeasureGeometry {
        measure,
        from,
        to,
        extent,
    };
    vec![
        m("shoulder_breadth", "l_shoulder", "r_shoulder", Distance),
        m("upper_arm", "r_elbow", "r_shoulder", Vertical),
        m("forearm", "r_elbow", "r_wrist", Distance),
        m("hand", "r_wrist", "r_fingertip", Distance),
        m(
            "head_neck",
            "joint:neck_axial_rotation",
            "head_top",
            Vertical,
        ),
    ]
}

fn arm_parts() -> Vec<(&'static str, Part, &'static str)> {
    use Part::*;
    vec![
        ("neck_axial_rotation", D0, "trunk"),
        ("neck_flexion", Link, "head_neck"),
        ("r_clavicle_protraction", D0, "trunk"),
        ("l_clavicle_retraction", D0, "trunk"),
        ("r_clavicle_protraction", A, "shoulder_breadth"),
        ("l_clavicle_retraction", A, "shoulder_breadth"),
        ("{s}_clavicle_elevation", A, "shoulder_breadth"),
        ("{s}_clavicle_elevation", Link, "shoulder_breadth"),
        ("{s}_shoulder_flexion", D0, "shoulder_breadth"),
        ("{s}_shoulder_rotation", D0, "upper_arm"),
        ("{s}_shoulder_rotation", Link, "upper_arm"),
        ("{s}_forearm_pronation", D0, "forearm"),
        ("{s}_forearm_pronation", Link, "forearm"),
        ("{s}_wrist_deviation", Link, "hand"),
    ]
}

fn arm_segments() -> Vec<(&'static str, Part, Segment)> {
    vec![
        ("neck_flexion", Part::Link, Segment::Head),
        ("{s}_shoulder_rotation", Part::Link, Segment::UpperArm),
        ("{s}_forearm_pronation", Part::Link, Segment::Forearm),
        ("{s}_wrist_deviation", Part::Link, Segment::Hand),
    ]
}

fn segment_list(list: Vec<(&'static str, Part, Segment)>) -> Vec<(String, Segment)> {
    let mut out = Vec::new();
    for (name, _, seg) in list {
        for n in sides(&[(name, Part::Link, "")]) {
            out.push((n.0, seg));
        }
    }
    out
}

/// The map of a built-in model, if it has one (`upper_body`, `whole_body`,
/// `whole_body_female`).
pub fn segment_map(model: &str) -> Option<SegmentMap> {
    use Part::*;
    match model {
        "upper_body" => {
            let mut measures = arm_measures();
            measures.push(MeasureGeometry {
                measure: "trunk",
                from: "joint:base",
                to: "r_shoulder",
                extent: Extent::Vertical,
            });
            let mut parts = arm_parts();
            parts.extend([
                ("lumbar_axial_rotation", D0, "trunk"),
                ("lumbar_flexion", Link, "trunk"),
                ("thoracic_axial_rotation", D0, "trunk"),
                ("thoracic_flexion", Link, "trunk"),
                ("upper_thoracic_axial_rotation", D0, "trunk"),
                ("upper_thoracic_flexion", Link, "trunk"),
            ]);
            let mut segs = arm_segments();
            segs.extend([
                ("lumbar_flexion", Link, Segment::LowerTrunk),
                ("thoracic_flexion", Link, Segment::MiddleTrunk),
                ("upper_thoracic_flexion", Link, Segment::UpperTrunk),
            ]);
            Some(SegmentMap {
                measures,
                parts: sides(&parts),
                floor: None,
                segments: segment_list(segs),
            })
        }
        "whole_body" | "whole_body_female" => {
            let mut measures = arm_measures();
            let m = |measure, from, to, extent| MeasureGeometry {
                measure,
                from,
                to,
                extent,
            };
            measures.extend([
                m("trunk", "r_hip", "r_shoulder", Extent::Vertical),
                m("thigh", "r_hip", "r_knee", Extent::Distance),
                m("shank", "r_knee", "r_ankle", Extent::Distance),
                m("foot", "r_heel", "r_toe_tip", Extent::Forward),
            ]);
            let mut parts = arm_parts();
            parts.retain(|p| p.0 != "r_clavicle_protraction" && p.0 != "l_clavicle_retraction");
            parts.extend([
                ("r_clavicle_protraction", D0, "trunk"),
                ("l_clavicle_retraction", D0, "trunk"),
                ("r_clavicle_protraction", A, "shoulder_breadth"),
                ("l_clavicle_retraction", A, "shoulder_breadth"),
                ("pelvis_rotation", Link, "trunk"),
                ("lumbar_extension", A, "trunk"),
                ("lumbar_rotation", D0, "trunk"),
                ("thoracic_lateral_bending", A, "trunk"),
                ("thoracic_lateral_bending", Link, "trunk"),
                ("upper_thoracic_axial_rotation", Link, "trunk"),
                ("{s}_hip_rotation", D0, "thigh"),
                ("{s}_hip_rotation", Link, "thigh"),
                ("{s}_knee_flexion", A, "shank"),
                ("{s}_knee_flexion", Link, "shank"),
                ("{s}_subtalar_inversion", A, "foot"),
                ("{s}_subtalar_inversion", D0, "foot"),
                ("{s}_subtalar_inversion", Link, "foot"),
                ("{s}_mtp_flexion", Link, "foot"),
            ]);
            let mut segs = arm_segments();
            segs.extend([
                ("pelvis_rotation", Link, Segment::LowerTrunk),
                ("thoracic_lateral_bending", Link, Segment::MiddleTrunk),
                ("upper_thoracic_axial_rotation", Link, Segment::UpperTrunk),
                ("{s}_hip_rotation", Link, Segment::Thigh),
                ("{s}_knee_flexion", Link, Segment::Shank),
                ("{s}_subtalar_inversion", Link, Segment::Foot),
                ("{s}_mtp_flexion", Link, Segment::Foot),
            ]);
            let floor = ["r_heel", "l_heel", "r_mt1", "r_mt5", "l_mt1", "l_mt5"];
            Some(SegmentMap {
                measures,
                parts: sides(&parts),
                floor: Some((floor.to_vec(), "pelvis_z")),
                segments: segment_list(segs),
            })
        }
        _ => None,
    }
}
