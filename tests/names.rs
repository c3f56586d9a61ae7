//! The backend's named enums read back from their names, and a wrong name says what it may be.
use rfslam_graph::optimizers::{FillOrdering, InitialGuess, LinearSolver, Minimizer};
use rfslam_graph::EdgeKind;

#[test]
fn names_round_trip() {
    for m in Minimizer::ALL {
        assert_eq!(m.to_string().parse::<Minimizer>(), Ok(m));
    }
    for l in LinearSolver::ALL {
        assert_eq!(LinearSolver::from_name(l.name()), Some(l));
    }
    assert_eq!("lago".parse(), Ok(InitialGuess::Lago));
    assert_eq!("amd".parse(), Ok(FillOrdering::Amd));
    assert_eq!(EdgeKind::ALL.len(), 3);
    let e = "tls".parse::<Minimizer>().unwrap_err();
    assert!(e.contains("lm, dogleg, gn"), "{e}");
}
