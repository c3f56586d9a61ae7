//! g2o's SE(2) records, as its `types_slam2d` registers them: `VERTEX_SE2 id x y th`,
//! `EDGE_SE2 i j dx dy dth I11 I12 I13 I22 I23 I33`, `EDGE_PRIOR_SE2 id x y th I11 I12 I13 I22 I23 I33`
//! and `FIX id...`. Priors are also read as `EDGE_SE2_PRIOR`, which earlier rfslam versions wrote.
use super::records::{for_each_record, GraphBuilder};
use super::{GraphFormat, LoadedGraph};
use crate::error::Result;
use crate::graph::PoseGraph;
use crate::variables::Pose2;
use std::io::{BufRead, Write};
use std::path::Path;

/// Reads a g2o stream; `file` names it in errors.
pub fn read<R: BufRead>(reader: R, file: &Path) -> Result<LoadedGraph> {
    let mut b = GraphBuilder::default();
    for_each_record(reader, file, |f| {
        match f.tag {
            "VERTEX_SE2" => {
                f.expect_len(4, "id x y theta")?;
                let id = f.id(0)?;
                let [x, y, th] = f.nums::<3>(1)?;
                b.vertex(&f, id, Pose2::new(x, y, th))?;
            }
            "EDGE_SE2" => {
                f.expect_len(11, "i j dx dy dtheta I11 I12 I13 I22 I23 I33")?;
                let (i, j) = (f.id(0)?, f.id(1)?);
                let [dx, dy, dth] = f.nums::<3>(2)?;
                let info = f.information(f.nums::<6>(5)?)?;
                b.edge(&f, Some(i), j, Pose2::new(dx, dy, dth), info)?;
            }
            "EDGE_PRIOR_SE2" | "EDGE_SE2_PRIOR" => {
                f.expect_len(10, "id x y theta I11 I12 I13 I22 I23 I33")?;
                let j = f.id(0)?;
                let [x, y, th] = f.nums::<3>(1)?;
                let info = f.information(f.nums::<6>(4)?)?;
                b.edge(&f, None, j, Pose2::new(x, y, th), info)?;
            }
            "FIX" => b.fix(&f)?,
            other => {
                return Err(f.err(format!(
                    "unsupported record {other:?} (rfslam reads VERTEX_SE2, EDGE_SE2, EDGE_PRIOR_SE2 and FIX)"
                )))
            }
        }
        Ok(())
    })?;
    b.finish(file, GraphFormat::G2o)
}

/// Writes vertices, `FIX` lines for fixed vertices, then edges. Numbers use Rust's shortest exact
/// representation, so reading the file back gives the same bits.
pub fn write<W: Write>(graph: &PoseGraph, w: &mut W) -> std::io::Result<()> {
    for v in graph.vertices() {
        writeln!(
            w,
            "VERTEX_SE2 {} {} {} {}",
            v.id, v.pose.x, v.pose.y, v.pose.theta
        )?;
    }
    super::records::write_fixed(graph, w)?;
    let vs = graph.vertices();
    for e in graph.edges() {
        let z = e.measurement;
        let u = e.information.upper_triangle();
        match e.from {
            Some(i) => write!(
                w,
                "EDGE_SE2 {} {} {} {} {}",
                vs[i].id, vs[e.to].id, z.x, z.y, z.theta
            )?,
            None => write!(
                w,
                "EDGE_PRIOR_SE2 {} {} {} {}",
                vs[e.to].id, z.x, z.y, z.theta
            )?,
        }
        for v in u {
            write!(w, " {v}")?;
        }
        writeln!(w)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;

    fn parse(text: &str) -> Result<LoadedGraph> {
        read(text.as_bytes(), Path::new("test.g2o"))
    }

    fn parse_err(text: &str) -> (usize, String) {
        match parse(text) {
            Err(Error::Parse { line, reason, .. }) => (line, reason),
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    const SMALL: &str = "# a comment\n\
        VERTEX_SE2 0 0 0 0\n\
        VERTEX_SE2 1 1.0 0.1 0.05\n\
        VERTEX_SE2 2 2.0 0.0 1.6\n\
        FIX 0\n\
        EDGE_SE2 0 1 1 0 0 10 0 0 10 0 100\n\
        EDGE_SE2 1 2 1 0 1.57 10 1 0 10 0 100\n\
        EDGE_SE2 0 2 2 0 1.57 1 0 0 1 0 1\n";

    #[test]
    fn reads_and_round_trips() {
        let g = parse(SMALL).unwrap().graph;
        assert_eq!(g.vertices().len(), 3);
        assert_eq!(g.edges().len(), 3);
        assert!(g.vertices()[0].fixed);
        assert_eq!(g.edges()[1].information.matrix()[(0, 1)], 1.0);
        let mut out = Vec::new();
        write(&g, &mut out).unwrap();
        let back = read(out.as_slice(), Path::new("back.g2o")).unwrap().graph;
        assert_eq!(back, g);
    }

    #[test]
    fn composes_initial_guess_without_vertices() {
        let text = "EDGE_SE2 0 1 1 0 1.5707963267948966 1 0 0 1 0 1\n\
                    EDGE_SE2 1 2 1 0 0 1 0 0 1 0 1\n\
                    EDGE_SE2 2 0 5 5 0 1 0 0 1 0 1\n";
        let l = parse(text).unwrap();
        assert!(l.composed_initial_guess);
        let p = l.graph.poses();
        assert_eq!(p[0], Pose2::IDENTITY);
        assert!((p[1].x - 1.0).abs() < 1e-12 && p[1].y.abs() < 1e-12);
        // Second step goes along +y after the 90 degree turn, not through the loop edge 2 -> 0.
        assert!((p[2].x - 1.0).abs() < 1e-12 && (p[2].y - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_input_names_line_and_reason() {
        let (l, r) = parse_err("VERTEX_SE2 0 0 0\n");
        assert_eq!(l, 1);
        assert!(r.contains("needs 4 values"), "{r}");
        let (l, r) = parse_err("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 x 0 0\n");
        assert_eq!(l, 2);
        assert!(r.contains("not a number"), "{r}");
        let (_, r) = parse_err("VERTEX_SE2 0 nan 0 0\n");
        assert!(r.contains("NaN"), "{r}");
        let (_, r) = parse_err("VERTEX_SE2 0 inf 0 0\n");
        assert!(r.contains("NaN and infinity"), "{r}");
        let (l, r) = parse_err("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 1 0 0\n");
        assert_eq!(l, 2);
        assert!(
            r.contains("duplicate vertex id 0") && r.contains("line 1"),
            "{r}"
        );
        let (l, r) = parse_err("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 9 1 0 0 1 0 0 1 0 1\n");
        assert_eq!(l, 2);
        assert!(r.contains("unknown vertex id 9"), "{r}");
        let (_, r) =
            parse_err("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 -1 0 1\n");
        assert!(r.contains("not positive definite"), "{r}");
        let (_, r) = parse_err("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 0 1 0 0 1 0 0 1 0 1\n");
        assert!(r.contains("to itself"), "{r}");
        let (_, r) = parse_err("VERTEX_SE2 -1 0 0 0\n");
        assert!(r.contains("not a vertex id"), "{r}");
        let (_, r) = parse_err("VERTEX_XY 0 0 0\n");
        assert!(r.contains("unsupported record"), "{r}");
        let (l, r) = parse_err("VERTEX_SE2 0 0 0 0\nFIX 3\n");
        assert_eq!(l, 2);
        assert!(
            r.contains("FIX") && r.contains("unknown vertex id 3"),
            "{r}"
        );
        let (_, r) = parse_err("# only a comment\n");
        assert!(r.contains("no vertices and no edges"), "{r}");
    }
}
