//! A floor's plan, for drawing under the walks: its size in metres (ILC `floor_info.json`) and its
//! outlines (ILC `geojson_map.json`: the floor and its shops as lon/lat polygons). The floor feature's
//! lon/lat bounding box spans the floor's `width x height` metres (the frame of the ILC waypoints), so
//! outlines are mapped linearly from that box.
use crate::error::{Error, Result};
use serde_json::Value;
use std::path::Path;

/// Outlines in floor metres.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FloorPlan {
    /// The floor's extent along x, m.
    pub width: f64,
    /// The floor's extent along y, m.
    pub height: f64,
    /// Closed rings (floor outline first when there is one), each as its vertices.
    pub rings: Vec<Vec<[f64; 2]>>,
    /// Wall segments (a simulated building's).
    pub walls: Vec<([f64; 2], [f64; 2])>,
}

impl FloorPlan {
    /// The plan of an ILC floor folder; `None` when it has no `floor_info.json`. A missing or unreadable
    /// GeoJSON leaves the plan as the floor's rectangle, with a warning.
    pub fn read_ilc(floor: &Path, warnings: &mut Vec<String>) -> Result<Option<FloorPlan>> {
        let info = floor.join("floor_info.json");
        if !info.is_file() {
            return Ok(None);
        }
        let (width, height) = read_floor_size(&info)?;
        let rect = vec![[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]];
        let mut plan = FloorPlan {
            width,
            height,
            rings: vec![rect],
            walls: Vec::new(),
        };
        let geo = floor.join("geojson_map.json");
        if geo.is_file() {
            match read_geojson(&geo, width, height) {
                Ok(rings) if !rings.is_empty() => plan.rings = rings,
                Ok(_) => {}
                Err(e) => warnings.push(format!("{e}: the floor is drawn as its rectangle")),
            }
        }
        Ok(Some(plan))
    }

    /// Every ring edge and wall, for a plot's background.
    pub fn segments(&self) -> Vec<([f64; 2], [f64; 2])> {
        self.rings
            .iter()
            .flat_map(|r| (0..r.len()).map(move |k| (r[k], r[(k + 1) % r.len()])))
            .chain(self.walls.iter().copied())
            .collect()
    }
}

/// A floor's size in metres, at most this: ILC's floors are 60-300 m across.
const FLOOR_SIZE_MAX: f64 = 10_000.0;

/// `map_info.width` and `height` of an ILC `floor_info.json`, metres.
pub(crate) fn read_floor_size(info: &Path) -> Result<(f64, f64)> {
    let text = crate::error::read_text(info)?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| Error::parse(info, e.line(), e.to_string()))?;
    let size = |k: &str| {
        let bad = || {
            let got = match v["map_info"][k].as_f64() {
                Some(x) => crate::dataset::limits::shown(x),
                None => v["map_info"][k].to_string(),
            };
            let why = format!("map_info.{k} must be a size in metres, above 0 and at most {FLOOR_SIZE_MAX}, got {got}");
            Error::parse(info, 1, why)
        };
        (v["map_info"][k].as_f64())
            .filter(|x| *x > 0.0 && *x <= FLOOR_SIZE_MAX)
            .ok_or_else(bad)
    };
    Ok((size("width")?, size("height")?))
}

/// The outer and inner rings of every polygon, mapped from the floor feature's lon/lat box (or the box
/// of everything when no feature is marked `floor`).
fn read_geojson(path: &Path, width: f64, height: f64) -> Result<Vec<Vec<[f64; 2]>>> {
    let text = crate::error::read_text(path)?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| Error::parse(path, e.line(), e.to_string()))?;
    let features = v["features"]
        .as_array()
        .ok_or_else(|| Error::parse(path, 1, "no `features` array"))?;
    let mut rings_of: Vec<(bool, Vec<Vec<[f64; 2]>>)> = Vec::new();
    for f in features {
        let is_floor = f["properties"]["type"] == "floor" || f["properties"]["category"] == "floor";
        let mut rings = Vec::new();
        collect_rings(&f["geometry"]["coordinates"], &mut rings);
        rings_of.push((is_floor, rings));
    }
    let bbox = |only_floor: bool| {
        let mut b: Option<[f64; 4]> = None;
        for p in rings_of
            .iter()
            .filter(|(fl, _)| *fl || !only_floor)
            .flat_map(|(_, r)| r.iter().flatten())
        {
            let v = b.get_or_insert([p[0], p[1], p[0], p[1]]);
            v[0] = v[0].min(p[0]);
            v[1] = v[1].min(p[1]);
            v[2] = v[2].max(p[0]);
            v[3] = v[3].max(p[1]);
        }
        b
    };
    let Some([lon0, lat0, lon1, lat1]) = bbox(true).or_else(|| bbox(false)) else {
        return Ok(Vec::new());
    };
    if !(lon1 > lon0 && lat1 > lat0) {
        return Err(Error::parse(path, 1, "the floor outline has no extent"));
    }
    let to_m = |p: &[f64; 2]| {
        [
            (p[0] - lon0) / (lon1 - lon0) * width,
            (p[1] - lat0) / (lat1 - lat0) * height,
        ]
    };
    // The floor outline first.
    rings_of.sort_by_key(|(fl, _)| !*fl);
    Ok(rings_of
        .iter()
        .flat_map(|(_, r)| r.iter().map(|ring| ring.iter().map(to_m).collect()))
        .collect())
}

/// Rings of a (Multi)Polygon's coordinates: arrays of `[lon, lat]` at any depth.
fn collect_rings(c: &Value, out: &mut Vec<Vec<[f64; 2]>>) {
    let Some(items) = c.as_array() else {
        return;
    };
    let is_point = |x: &Value| {
        x.as_array()
            .is_some_and(|p| p.len() >= 2 && p[0].is_f64() | p[0].is_i64() | p[0].is_u64())
    };
    if !items.is_empty() && items.iter().all(is_point) {
        let ring: Vec<[f64; 2]> = items
            .iter()
            .filter_map(|p| Some([p[0].as_f64()?, p[1].as_f64()?]))
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .collect();
        if ring.len() >= 3 {
            out.push(ring);
        }
    } else {
        for i in items {
            collect_rings(i, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outlines_map_from_the_floor_box_to_metres() {
        let dir = std::env::temp_dir().join(format!("rfslam_floor_plan_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("floor_info.json"),
            r#"{"map_info": {"height": 50.0, "width": 100.0}}"#,
        )
        .unwrap();
        std::fs::write(
            dir.join("geojson_map.json"),
            r#"{"type": "FeatureCollection", "features": [
              {"type": "Feature", "properties": {"type": "floor"}, "geometry": {"type": "MultiPolygon",
               "coordinates": [[[[120.0, 30.0], [120.002, 30.0], [120.002, 30.001], [120.0, 30.001]]]]}},
              {"type": "Feature", "properties": {"name": "shop"}, "geometry": {"type": "Polygon",
               "coordinates": [[[120.001, 30.0005], [120.0015, 30.0005], [120.0015, 30.001]]]}}]}"#,
        )
        .unwrap();
        let mut w = Vec::new();
        let plan = FloorPlan::read_ilc(&dir, &mut w).unwrap().unwrap();
        assert!(w.is_empty());
        assert_eq!(plan.rings.len(), 2);
        let shop = &plan.rings[1];
        for (got, want) in shop.iter().zip([[50.0, 25.0], [75.0, 25.0], [75.0, 50.0]]) {
            assert!(
                (got[0] - want[0]).abs() < 1e-6 && (got[1] - want[1]).abs() < 1e-6,
                "{got:?}"
            );
        }
        assert_eq!(plan.segments().len(), 4 + 3);
        // A broken GeoJSON: the rectangle, and a warning naming the file.
        std::fs::write(dir.join("geojson_map.json"), "{ not json").unwrap();
        let plan = FloorPlan::read_ilc(&dir, &mut w).unwrap().unwrap();
        assert_eq!(plan.rings.len(), 1);
        assert!(w[0].contains("geojson_map.json"), "{w:?}");
        // A floor no building has is an error naming floor_info.json (it used to reach the plan's
        // reader as an outline of no area, blamed on geojson_map.json).
        for size in ["1e308", "0", "-5", "\"wide\""] {
            let info = format!(r#"{{"map_info": {{"height": 50.0, "width": {size}}}}}"#);
            std::fs::write(dir.join("floor_info.json"), info).unwrap();
            let e = FloorPlan::read_ilc(&dir, &mut w).unwrap_err().to_string();
            assert!(
                e.contains("floor_info.json:1: map_info.width must be a size in metres"),
                "{e}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
