//! motus-ocp
