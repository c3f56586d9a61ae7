//! A floor plan's areas, for estimating (not only drawing): the floor outline and the rooms, each room
//! walkable or not. Two formats, both GeoJSON FeatureCollections of Polygons and MultiPolygons:
//! - ILC's `geojson_map.json` (lon/lat), mapped to floor metres from the floor's lon/lat box onto
//!   `floor_info.json`'s `width x height` (as `floor_plan` does for plots);
//! - a plan in metres, in the walks' frame: the same with `"units": "m"` at the top level.
//!
//! The outline is the feature whose `properties.type` (or `category`) is `"floor"`, else the first
//! feature; every other polygon is a room. A room is walkable when its `properties.walkable` says so,
//! else when its `properties.name` is one of the walkable names (case-insensitive).
use crate::dataset::limits::Quantity;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;

/// One polygon of a plan, in floor metres: its rings (outer first, holes after).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Polygon {
    /// The name the plan gives it (empty when none).
    pub name: String,
    /// Whether walking through it is allowed (open areas, escalators): it is not cut from the area.
    pub walkable: bool,
    /// Closed rings, each as its vertices.
    pub rings: Vec<Vec<[f64; 2]>>,
}

/// A plan's areas: the outline and the rooms.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanAreas {
    /// The floor's outline (its holes are not walkable).
    pub outline: Polygon,
    /// The rooms and shops.
    pub rooms: Vec<Polygon>,
}

/// Reads the plan at `path`. A lon/lat plan needs the floor's size in metres: `floor_info.json` next to
/// it, else `floor_size`. Every problem is an error naming the file and the feature.
pub fn read_plan_areas(
    path: &Path,
    floor_size: Option<(f64, f64)>,
    walkable_names: &[String],
) -> Result<PlanAreas> {
    let text = crate::error::read_text(path)?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| Error::parse(path, e.line(), e.to_string()))?;
    let bad = |m: String| Error::parse(path, 1, m);
    let features = v["features"]
        .as_array()
        .ok_or_else(|| bad("not a GeoJSON FeatureCollection: no `features` array".into()))?;
    let metres = match &v["units"] {
        Value::Null => false,
        u if matches!(u.as_str(), Some("m" | "metres" | "meters")) => true,
        u => {
            return Err(bad(format!(
                "\"units\" is {u}: a plan in metres says \"m\"; a lon/lat plan has no units"
            )))
        }
    };
    let mut polygons: Vec<(bool, Polygon)> = Vec::new();
    for (i, f) in features.iter().enumerate() {
        let g = &f["geometry"];
        let p = &f["properties"];
        let is_floor = p["type"] == "floor" || p["category"] == "floor";
        let depth = match g["type"].as_str() {
            Some("Polygon") => 1,
            Some("MultiPolygon") => 2,
            // Points and lines are labels; but an outline that is not an area is a broken plan.
            _ if is_floor => {
                return Err(bad(format!(
                    "feature {i} is the floor outline, but its geometry is {}, not a Polygon or MultiPolygon",
                    g["type"]
                )))
            }
            _ => continue,
        };
        let mut rings = Vec::new();
        rings_of(&g["coordinates"], depth, &mut rings)
            .map_err(|m| bad(format!("feature {i}: {m}")))?;
        // A vertex far outside the plan's range would stretch the raster or squash every other vertex.
        for q in rings.iter().flatten() {
            let why = if metres {
                q.iter().find_map(|&c| Quantity::Coordinate.out_of_range(c))
            } else {
                (q[0].abs() > 180.0 || q[1].abs() > 90.0).then(|| {
                    format!("[{:e}, {:e}] is not a longitude and latitude in degrees (a plan in metres says \"units\": \"m\")", q[0], q[1])
                })
            };
            if let Some(why) = why {
                return Err(bad(format!("feature {i}: a vertex {why}")));
            }
        }
        let name = p["name"].as_str().unwrap_or("").to_string();
        let walkable = p["walkable"]
            .as_bool()
            .unwrap_or_else(|| (walkable_names.iter()).any(|w| w.eq_ignore_ascii_case(&name)));
        polygons.push((
            is_floor,
            Polygon {
                name,
                walkable,
                rings,
            },
        ));
    }
    if polygons.is_empty() {
        return Err(bad("no Polygon or MultiPolygon feature".into()));
    }
    let marked = polygons.iter().position(|(f, _)| *f);
    if !metres {
        let (w, h) = floor_size_next_to(path)?.or(floor_size).ok_or_else(|| {
            bad("a lon/lat plan needs the floor's size: a floor_info.json next to it (or give a plan in metres, with \"units\": \"m\")".into())
        })?;
        let boxed = polygons.iter().filter(|(f, _)| *f || marked.is_none());
        let pts: Vec<[f64; 2]> = boxed
            .flat_map(|(_, p)| p.rings.iter().flatten())
            .copied()
            .collect();
        let lo = pts
            .iter()
            .fold([f64::INFINITY; 2], |a, p| [a[0].min(p[0]), a[1].min(p[1])]);
        let hi = (pts.iter()).fold([f64::NEG_INFINITY; 2], |a, p| {
            [a[0].max(p[0]), a[1].max(p[1])]
        });
        if !(hi[0] > lo[0] && hi[1] > lo[1]) {
            return Err(bad("the floor outline has no extent".into()));
        }
        for p in polygons
            .iter_mut()
            .flat_map(|(_, p)| p.rings.iter_mut().flatten())
        {
            *p = [
                (p[0] - lo[0]) / (hi[0] - lo[0]) * w,
                (p[1] - lo[1]) / (hi[1] - lo[1]) * h,
            ];
        }
    }
    let outline = polygons.remove(marked.unwrap_or(0)).1;
    let area: f64 = outline.rings.first().map_or(0.0, |r| ring_area(r).abs());
    if area.is_nan() || area <= 0.0 {
        return Err(bad("the floor outline has no area".into()));
    }
    Ok(PlanAreas {
        outline,
        rooms: polygons.into_iter().map(|(_, p)| p).collect(),
    })
}

/// `width x height` from the `floor_info.json` beside `plan`, when there is one.
fn floor_size_next_to(plan: &Path) -> Result<Option<(f64, f64)>> {
    let info = plan.with_file_name("floor_info.json");
    if !info.is_file() {
        return Ok(None);
    }
    super::floor_plan::read_floor_size(&info).map(Some)
}

/// The rings of a Polygon's (`depth` 1) or MultiPolygon's (2) coordinates.
fn rings_of(
    c: &Value,
    depth: usize,
    out: &mut Vec<Vec<[f64; 2]>>,
) -> std::result::Result<(), String> {
    let items = c.as_array().ok_or("coordinates are not an array")?;
    if depth == 2 {
        return items.iter().try_for_each(|p| rings_of(p, 1, out));
    }
    for ring in items {
        let pts = ring.as_array().ok_or("a ring is not an array")?;
        let ring: Vec<[f64; 2]> = pts
            .iter()
            .map(|p| match (p[0].as_f64(), p[1].as_f64()) {
                (Some(x), Some(y)) if x.is_finite() && y.is_finite() => Ok([x, y]),
                _ => Err(format!("a vertex is not two finite numbers: {p}")),
            })
            .collect::<std::result::Result<_, _>>()?;
        if ring.len() < 3 {
            return Err(format!(
                "a ring of {} points (a polygon needs 3)",
                ring.len()
            ));
        }
        out.push(ring);
    }
    Ok(())
}

/// The shoelace area, signed.
fn ring_area(r: &[[f64; 2]]) -> f64 {
    let n = r.len();
    0.5 * (0..n)
        .map(|k| r[k][0] * r[(k + 1) % n][1] - r[(k + 1) % n][0] * r[k][1])
        .sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("rfslam_plan_areas_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn a_plan_in_metres_and_its_walkable_rooms() {
        let p = write(
            "m.json",
            r#"{"type": "FeatureCollection", "units": "m", "features": [
              {"type": "Feature", "properties": {"name": "shop"}, "geometry": {"type": "Polygon",
               "coordinates": [[[0, 0], [5, 0], [5, 5]]]}},
              {"type": "Feature", "properties": {"type": "floor"}, "geometry": {"type": "MultiPolygon",
               "coordinates": [[[[0, 0], [10, 0], [10, 10], [0, 10]]]]}},
              {"type": "Feature", "properties": {"name": "Escalator"}, "geometry": {"type": "Polygon",
               "coordinates": [[[6, 6], [7, 6], [7, 7]]]}},
              {"type": "Feature", "properties": {"name": "x", "walkable": true}, "geometry": {"type": "Polygon",
               "coordinates": [[[8, 8], [9, 8], [9, 9]]]}}]}"#,
        );
        let a = read_plan_areas(&p, None, &["escalator".into()]).unwrap();
        assert_eq!(a.outline.rings[0][2], [10.0, 10.0]);
        let walkable: Vec<bool> = a.rooms.iter().map(|r| r.walkable).collect();
        assert_eq!(walkable, [false, true, true]);
    }

    #[test]
    fn bad_plans_are_errors_naming_the_file_and_the_problem() {
        let cases = [
            ("a.json", "{ not json", "a.json"),
            ("b.json", r#"{"type": "Feature"}"#, "no `features` array"),
            ("c.json", r#"{"units": "m", "features": []}"#, "no Polygon"),
            (
                "d.json",
                r#"{"units": "m", "features": [{"geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, "x"], [1, 1]]]}}]}"#,
                "feature 0: a vertex is not two finite numbers",
            ),
            (
                "e.json",
                r#"{"units": "m", "features": [{"geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 1]]]}}]}"#,
                "a ring of 2 points",
            ),
            (
                "f.json",
                r#"{"features": [{"geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1]]]}}]}"#,
                "needs the floor's size",
            ),
            (
                "g.json",
                r#"{"units": "km", "features": []}"#,
                "\"units\" is \"km\"",
            ),
            (
                "h.json",
                r#"{"units": "m", "features": [{"properties": {"type": "floor"}, "geometry": {"type": "Point", "coordinates": [0, 0]}}]}"#,
                "feature 0 is the floor outline, but its geometry is \"Point\"",
            ),
            (
                "i.json",
                r#"{"units": "m", "features": [{"geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1e308, 0], [1, 1]]]}}]}"#,
                "feature 0: a vertex 1e308 is beyond 1e6 m",
            ),
            (
                "j.json",
                r#"{"features": [{"geometry": {"type": "Polygon", "coordinates": [[[0, 0], [500, 0], [1, 1]]]}}]}"#,
                "feature 0: a vertex [5e2, 0e0] is not a longitude and latitude",
            ),
        ];
        for (name, text, want) in cases {
            let p = write(name, text);
            let e = read_plan_areas(&p, None, &[]).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains(name), "{name}: {e}");
        }
    }
}
