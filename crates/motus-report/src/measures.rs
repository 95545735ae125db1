//! The ergonomic measures of a result as `result.json` carries them (computed by
//! [`crate::ergonomics`]; apart from it so that the result file can hold them without
//! the two modules importing each other).

use motus_ocp::task::{Coupling, LiftDuration};
use serde::{Deserialize, Serialize};

/// All measures of one result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ergonomics {
    pub joints: Vec<JointLoad>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l5s1: Option<SpineMoment>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub niosh: Option<NioshResult>,
}

/// One joint's torque measures (N m, or N for a prismatic joint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLoad {
    pub joint: String,
    pub peak: f64,
    pub rms: f64,
    /// Peak torque as % of the limit in its sense; absent for an unlimited joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_percent_of_limit: Option<f64>,
}

/// The net moment at L5/S1, N m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpineMoment {
    /// The joint whose subtree is the body above L5/S1.
    pub joint: String,
    /// Peak of |M|.
    pub peak: f64,
    /// RMS of |M| in time.
    pub rms: f64,
    /// Peak |M_x|, |M_y|, |M_z| (world: lateral bending, flexion-extension, axial
    /// twisting for an upright trunk).
    pub peak_components: [f64; 3],
}

/// The revised NIOSH lifting equation at both ends of a lift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NioshResult {
    pub load_kg: f64,
    pub frequency: f64,
    pub duration: LiftDuration,
    pub coupling: Coupling,
    /// Vertical travel distance, cm.
    pub d_cm: f64,
    pub origin: NioshEnd,
    pub destination: NioshEnd,
    /// min(origin, destination), kg
    pub rwl: f64,
    /// max(origin, destination)
    pub lifting_index: f64,
}

/// One end of a lift: locations (cm, deg), multipliers and limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NioshEnd {
    pub h_cm: f64,
    pub v_cm: f64,
    pub a_deg: f64,
    pub hm: f64,
    pub vm: f64,
    pub dm: f64,
    pub am: f64,
    pub fm: f64,
    pub cm: f64,
    pub rwl: f64,
    pub lifting_index: f64,
}
