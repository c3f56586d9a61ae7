//! What the command line runs beyond one pipeline run: many datasets ([`batch`]), the paper's
//! experiment on a simulated building ([`demo`]), the backend's own demo ([`solver_demo`]),
//! leave-one-out and sweeps ([`experiments`]), and `rfslam solve`'s JSON report ([`solve_report`]).
pub mod batch;
pub mod demo;
pub mod experiments;
pub mod solve_report;
pub mod solver_demo;
