//! Fuzz-style tests of the g2o readers, 2-D and 3-D: a valid file with random damage (fields dropped,
//! replaced by junk or by extreme numbers, lines swapped in from the other dimension) is read as a graph
//! or rejected with an error naming a line of the file, and never panics.
use proptest::prelude::*;
use rfslam_graph::io::{g2o, g2o3};
use rfslam_graph::Error;
use std::path::Path;

const INFO3: &str = "100 0 0 0 0 0 100 0 0 0 0 100 0 0 0 25 0 0 25 0 25";

fn valid_3d() -> Vec<String> {
    vec![
        "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1".into(),
        "VERTEX_SE3:QUAT 1 1 0.1 0 0 0 0.1 0.995".into(),
        "VERTEX_SE3:QUAT 2 2 0 0.2 0.1 0 0 0.995".into(),
        "FIX 0".into(),
        format!("EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 {INFO3}"),
        format!("EDGE_SE3:QUAT 1 2 1 0 0 0 0 0 1 {INFO3}"),
        format!("EDGE_SE3:QUAT 0 2 2 0 0 0 0 0 1 {INFO3}"),
        format!("EDGE_SE3_PRIOR 2 0 2 0 0 0 0 0 1 {INFO3}"),
    ]
}

fn valid_2d() -> Vec<String> {
    vec![
        "VERTEX_SE2 0 0 0 0".into(),
        "VERTEX_SE2 1 1 0 0.1".into(),
        "FIX 0".into(),
        "EDGE_SE2 0 1 1 0 0.1 10 0 0 10 0 100".into(),
        "EDGE_PRIOR_SE2 1 1 0 0.1 10 0 0 10 0 100".into(),
    ]
}

/// One damage: (line, field, what), `what` picking the replacement.
fn damage(lines: &mut [String], line: usize, field: usize, what: u8, other: &[String]) {
    let n = lines.len();
    let l = &mut lines[line % n];
    let mut fields: Vec<String> = l.split_whitespace().map(str::to_string).collect();
    if fields.is_empty() {
        return;
    }
    let k = field % fields.len();
    match what % 8 {
        0 => {
            fields.remove(k);
        }
        1 => fields[k] = "x".into(),
        2 => fields[k] = "nan".into(),
        3 => fields[k] = "1e308".into(),
        4 => fields[k] = "-1".into(),
        5 => fields.push("7".into()),
        6 => fields[k] = "0".into(),
        _ => {
            *l = other[field % other.len()].clone();
            return;
        }
    }
    *l = fields.join(" ");
}

fn check(result: rfslam_graph::Result<()>, lines: usize) -> Result<(), TestCaseError> {
    match result {
        Ok(()) => Ok(()),
        Err(Error::Parse { line, reason, .. }) => {
            prop_assert!(line <= lines, "line {line} of {lines}: {reason}");
            prop_assert!(!reason.is_empty());
            Ok(())
        }
        Err(other) => Err(TestCaseError::fail(format!("not a parse error: {other}"))),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn damaged_3d_files_never_panic(hits in proptest::collection::vec((0usize..16, 0usize..40, any::<u8>()), 1..4)) {
        let mut lines = valid_3d();
        for (l, f, w) in hits {
            damage(&mut lines, l, f, w, &valid_2d());
        }
        let text = lines.join("\n") + "\n";
        let r = g2o3::read(text.as_bytes(), Path::new("fuzz.g2o")).map(|l| {
            // Whatever was read solves or fails cleanly.
            let _ = rfslam_graph::optimizers::solve3(&l.graph, &rfslam_graph::RustBackend, &Default::default());
        });
        check(r, lines.len())?;
    }

    #[test]
    fn damaged_2d_files_never_panic(hits in proptest::collection::vec((0usize..16, 0usize..20, any::<u8>()), 1..4)) {
        let mut lines = valid_2d();
        for (l, f, w) in hits {
            damage(&mut lines, l, f, w, &valid_3d());
        }
        let text = lines.join("\n") + "\n";
        let r = g2o::read(text.as_bytes(), Path::new("fuzz.g2o")).map(|_| ());
        check(r, lines.len())?;
    }
}
