//! Human and robot models as Denavit-Hartenberg kinematic trees, with the kinematics,
//! dynamics (eq. 7 of Wang et al. 2005) and exact derivatives that the motion
//! prediction builds on.
//!
//! * [`model`]: the immutable [`Model`] (topology, DH parameters, inertias, limits);
//! * [`file`](mod@file): model files (TOML/JSON), validation with errors naming file
//!   and key;
//! * [`builtin`](mod@builtin): the shipped models (the paper's two-link arm, a ~30-DOF
//!   upper body, a 49-DOF whole body on a floating pelvis, male and female);
//! * [`dynamics`]: forward kinematics, Jacobians, RNEA, CRBA, forward dynamics, all
//!   writing into a preallocated [`Data`] and generic over the scalar;
//! * [`derivatives`]: exact first and second derivatives of inverse dynamics (the
//!   weighted Hessian by second-order recursions);
//! * [`jacobian_derivative`]: d (J mu) / dq of a point Jacobian, for contact forces;
//! * [`mapping`]: OpenSim coordinates -> model joints (`models/*.opensim.toml`), for
//!   comparing predicted motions with measured ones;
//! * [`lanes`]: a dual number with several directions in a plain array, for the
//!   tangent passes of the reference weighted Hessian;
//! * [`spatial`]: the algebra all of them use (3-vectors, 3x3 matrices, 6-D spatial
//!   vectors, rigid-body inertias, DH twists), generic over the scalar.

pub mod builtin;
pub mod derivatives;
pub mod dynamics;
pub mod file;
pub mod input;
pub mod jacobian_derivative;
pub mod lanes;
pub mod mapping;
pub mod model;
pub mod spatial;

pub use builtin::{builtin, builtin_names, resolve_model};
pub use dynamics::{Data, ExternalForce};
pub use file::{load_model_file, ModelError};
pub use mapping::{builtin_opensim_mapping, load_opensim_mapping, OpenSimMapping};
pub use model::{Joint, JointKind, Link, Model, Point, Shape};
pub use spatial::Real;
