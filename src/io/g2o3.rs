//! g2o's SE(3) records, as its `types_slam3d` registers them:
//! `VERTEX_SE3:QUAT id x y z qx qy qz qw`, `EDGE_SE3:QUAT i j dx dy dz dqx dqy dqz dqw` followed by the
//! 21 upper-triangle entries of the 6x6 information (translation first, then the rotation's vector
//! part), and `FIX id...`. A prior is g2o's `EDGE_SE3_PRIOR id p x y z qx qy qz qw` + 21 entries, `p` a
//! `PARAMS_SE3OFFSET p x y z qx qy qz qw` that must be the identity (parameter 0 may go undeclared, as
//! earlier rfslam versions wrote it).
use super::records::{for_each_record, Fields, GraphBuilder};
use super::{GraphFormat, LoadedGraph};
use crate::error::Result;
use crate::graph::PoseGraph3;
use crate::variables::Pose3;
use std::io::{BufRead, Write};
use std::path::Path;

fn pose(f: &Fields<'_>, start: usize) -> Result<Pose3> {
    let [x, y, z, qx, qy, qz, qw] = f.nums::<7>(start)?;
    Pose3::from_xyz_quat([x, y, z], [qx, qy, qz, qw]).ok_or_else(|| {
        f.err(format!(
            "{}: the quaternion cannot be normalised (zero, or too large a norm)",
            f.tag
        ))
    })
}

/// Reads a 3-D g2o stream; `file` names it in errors.
pub fn read<R: BufRead>(reader: R, file: &Path) -> Result<LoadedGraph<Pose3>> {
    let mut b = GraphBuilder::<Pose3>::default();
    // Declared offsets (all the identity); parameter 0 needs no declaration.
    let mut params = std::collections::BTreeSet::from([0u64]);
    for_each_record(reader, file, |f| {
        match f.tag {
            "PARAMS_SE3OFFSET" => {
                f.expect_len(8, "id x y z qx qy qz qw")?;
                let id = f.id(0)?;
                let offset = pose(&f, 1)?;
                if offset.t.norm() > 0.0 || offset.q.angle() > 0.0 {
                    return Err(f.err("PARAMS_SE3OFFSET: only the identity offset is read"));
                }
                params.insert(id);
            }
            "VERTEX_SE3:QUAT" => {
                f.expect_len(8, "id x y z qx qy qz qw")?;
                let id = f.id(0)?;
                b.vertex(&f, id, pose(&f, 1)?)?;
            }
            "EDGE_SE3:QUAT" => {
                f.expect_len(30, "i j dx dy dz dqx dqy dqz dqw and 21 information entries")?;
                let (i, j) = (f.id(0)?, f.id(1)?);
                let info = f.information6(f.nums::<21>(9)?)?;
                b.edge(&f, Some(i), j, pose(&f, 2)?, info)?;
            }
            "EDGE_SE3_PRIOR" => {
                f.expect_len(30, "id 0 x y z qx qy qz qw and 21 information entries")?;
                let j = f.id(0)?;
                let p = f.id(1)?;
                if !params.contains(&p) {
                    return Err(f.err(format!(
                        "EDGE_SE3_PRIOR: parameter {p} is not declared by a PARAMS_SE3OFFSET line"
                    )));
                }
                let info = f.information6(f.nums::<21>(9)?)?;
                b.edge(&f, None, j, pose(&f, 2)?, info)?;
            }
            "FIX" => b.fix(&f)?,
            other => {
                return Err(f.err(format!(
                    "unsupported record {other:?} in a 3-D graph (rfslam reads VERTEX_SE3:QUAT, EDGE_SE3:QUAT, EDGE_SE3_PRIOR, PARAMS_SE3OFFSET and FIX)"
                )))
            }
        }
        Ok(())
    })?;
    b.finish(file, GraphFormat::G2o3)
}

/// Writes vertices, `FIX` lines, then edges, in Rust's shortest exact representation.
pub fn write<W: Write>(graph: &PoseGraph3, w: &mut W) -> std::io::Result<()> {
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    for v in graph.vertices() {
        writeln!(
            w,
            "VERTEX_SE3:QUAT {} {}",
            v.id,
            join(&v.pose.to_xyz_quat())
        )?;
    }
    super::records::write_fixed(graph, w)?;
    if graph.edges().iter().any(|e| e.from.is_none()) {
        // g2o reads a prior only with its offset parameter declared.
        writeln!(w, "PARAMS_SE3OFFSET 0 0 0 0 0 0 0 1")?;
    }
    let vs = graph.vertices();
    for e in graph.edges() {
        let z = join(&e.measurement.to_xyz_quat());
        let info = join(&e.information.upper_rows());
        match e.from {
            Some(i) => writeln!(w, "EDGE_SE3:QUAT {} {} {z} {info}", vs[i].id, vs[e.to].id)?,
            None => writeln!(w, "EDGE_SE3_PRIOR {} 0 {z} {info}", vs[e.to].id)?,
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;

    const INFO: &str = "1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 4 0 0 4 0 4";

    fn parse(text: &str) -> Result<LoadedGraph<Pose3>> {
        read(text.as_bytes(), Path::new("test.g2o"))
    }

    fn parse_err(text: &str) -> (usize, String) {
        match parse(text) {
            Err(Error::Parse { line, reason, .. }) => (line, reason),
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    #[test]
    fn reads_and_round_trips() {
        let text = format!(
            "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 1 0 0.5 0 0 0.3826834 0.9238795\n\
             FIX 0\nEDGE_SE3:QUAT 0 1 1 0 0.5 0 0 0.3826834 0.9238795 {INFO}\n\
             EDGE_SE3_PRIOR 1 0 1 0 0.5 0 0 0.3826834 0.9238795 {INFO}\n"
        );
        let g = parse(&text).unwrap().graph;
        assert_eq!((g.vertices().len(), g.edges().len()), (2, 2));
        assert!(g.vertices()[0].fixed);
        assert_eq!(g.edges()[0].information.matrix()[(3, 3)], 4.0);
        assert!(g.chi2() < 1e-12);
        let mut out = Vec::new();
        write(&g, &mut out).unwrap();
        let text = String::from_utf8(out.clone()).unwrap();
        assert!(
            text.contains("PARAMS_SE3OFFSET 0 0 0 0 0 0 0 1\n"),
            "{text}"
        );
        let back = read(out.as_slice(), Path::new("back.g2o")).unwrap().graph;
        assert_eq!(back, g);
    }

    #[test]
    fn priors_need_a_declared_identity_offset() {
        let v = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n";
        let prior = |p: u32| format!("EDGE_SE3_PRIOR 0 {p} 1 0 0 0 0 0 1 {INFO}\n");
        assert!(parse(&format!(
            "PARAMS_SE3OFFSET 3 0 0 0 0 0 0 1\n{v}{}",
            prior(3)
        ))
        .is_ok());
        let (l, r) = parse_err(&format!("{v}{}", prior(3)));
        assert_eq!(l, 2);
        assert!(r.contains("parameter 3 is not declared"), "{r}");
        let (l, r) = parse_err("PARAMS_SE3OFFSET 1 0.1 0 0 0 0 0 1\n");
        assert_eq!(l, 1);
        assert!(r.contains("only the identity offset"), "{r}");
    }

    #[test]
    fn composes_an_initial_guess_without_vertices() {
        let l = parse(&format!(
            "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0.7071068 0.7071068 {INFO}\n\
             EDGE_SE3:QUAT 1 2 1 0 0 0 0 0 1 {INFO}\n"
        ))
        .unwrap();
        assert!(l.composed_initial_guess);
        // After a quarter turn about z the second step goes along +y.
        let p = l.graph.poses();
        assert!((p[2].t - nalgebra::Vector3::new(1.0, 1.0, 0.0)).norm() < 1e-6);
    }

    #[test]
    fn bad_input_names_line_and_reason() {
        let v0 = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n";
        let (l, r) = parse_err(&format!("{v0}VERTEX_SE3:QUAT 1 0 0 0 0 0 1\n"));
        assert_eq!(l, 2);
        assert!(r.contains("needs 8 values"), "{r}");
        let (_, r) = parse_err("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 0\n");
        assert!(r.contains("cannot be normalised"), "{r}");
        let (_, r) = parse_err("VERTEX_SE3:QUAT 0 0 0 nan 0 0 0 1\n");
        assert!(r.contains("NaN"), "{r}");
        let bad_info = INFO.replacen("1", "-1", 1);
        let (l, r) = parse_err(&format!(
            "{v0}VERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\nEDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 {bad_info}\n"
        ));
        assert_eq!(l, 3);
        assert!(r.contains("not positive definite"), "{r}");
        let (_, r) = parse_err(&format!("{v0}EDGE_SE3:QUAT 0 7 1 0 0 0 0 0 1 {INFO}\n"));
        assert!(r.contains("unknown vertex id 7"), "{r}");
        let (_, r) = parse_err(&format!("{v0}EDGE_SE3:QUAT 0 0 1 0 0 0 0 0 1 {INFO}\n"));
        assert!(r.contains("to itself"), "{r}");
        let (l, r) = parse_err(&format!("{v0}VERTEX_SE2 1 0 0 0\n"));
        assert_eq!(l, 2);
        assert!(r.contains("unsupported record") && r.contains("3-D"), "{r}");
        let (_, r) = parse_err(&format!("{v0}EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 0\n"));
        assert!(r.contains("needs 30 values"), "{r}");
    }
}
