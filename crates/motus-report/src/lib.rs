//! motus-report
