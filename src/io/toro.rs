//! TORO's 2D records: `VERTEX2 id x y th` and `EDGE2 i j dx dy dth I11 I12 I22 I33 I13 I23` (note the
//! information order, which differs from g2o's).
use super::records::{for_each_record, GraphBuilder};
use super::{GraphFormat, LoadedGraph};
use crate::error::Result;
use crate::variables::Pose2;
use std::io::BufRead;
use std::path::Path;

/// Reads a TORO stream; `file` names it in errors.
pub fn read<R: BufRead>(reader: R, file: &Path) -> Result<LoadedGraph> {
    let mut b = GraphBuilder::default();
    for_each_record(reader, file, |f| {
        match f.tag {
            "VERTEX2" => {
                f.expect_len(4, "id x y theta")?;
                let id = f.id(0)?;
                let [x, y, th] = f.nums::<3>(1)?;
                b.vertex(&f, id, Pose2::new(x, y, th))?;
            }
            "EDGE2" => {
                f.expect_len(11, "i j dx dy dtheta I11 I12 I22 I33 I13 I23")?;
                let (i, j) = (f.id(0)?, f.id(1)?);
                let [dx, dy, dth] = f.nums::<3>(2)?;
                let [i11, i12, i22, i33, i13, i23] = f.nums::<6>(5)?;
                let info = f.information([i11, i12, i13, i22, i23, i33])?;
                b.edge(&f, Some(i), j, Pose2::new(dx, dy, dth), info)?;
            }
            other => {
                return Err(f.err(format!(
                    "unsupported record {other:?} (rfslam reads TORO's VERTEX2 and EDGE2)"
                )))
            }
        }
        Ok(())
    })?;
    b.finish(file, GraphFormat::Toro)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn information_order_is_toros() {
        // Read in g2o's order this would be SPD; in TORO's order I12 = 12 > sqrt(I11 I22), so it is not.
        let text = "VERTEX2 0 0 0 0\nVERTEX2 1 1 0 0\nEDGE2 0 1 1 0 0 11 12 1 33 0 0\n";
        assert!(read(text.as_bytes(), Path::new("t.graph")).is_err());
        // I11=4 I12=1 I22=3 I33=2 I13=0.5 I23=0.2.
        let text = "VERTEX2 0 0 0 0\nVERTEX2 1 1 0 0\nEDGE2 0 1 1 0 0 4 1 3 2 0.5 0.2\n";
        let g = read(text.as_bytes(), Path::new("t.graph")).unwrap().graph;
        let m = g.edges()[0].information.matrix();
        assert_eq!(
            [
                m[(0, 0)],
                m[(0, 1)],
                m[(1, 1)],
                m[(2, 2)],
                m[(0, 2)],
                m[(1, 2)]
            ],
            [4.0, 1.0, 3.0, 2.0, 0.5, 0.2]
        );
        assert_eq!(m[(2, 0)], 0.5);
    }
}
