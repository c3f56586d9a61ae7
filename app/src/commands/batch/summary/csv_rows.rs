//! The batch summary as CSV: one row per dataset, the columns of [`CSV_HEADER`].
use super::{figure, placed_of, placed_score, Row, Status};
use crate::pipeline::provenance::Provenance;

/// The summary CSV's columns.
pub const CSV_HEADER: [&str; 43] = [
    "dataset",
    "input",
    "status",
    "error",
    "walks",
    "nodes",
    "fingerprint_loops",
    "turning_loops",
    "chain_links",
    "walks_localized",
    "walks_placed",
    "walks_placeable",
    "overlap_group",
    "overlap_group_placed",
    "placed_median",
    "placed_p90",
    "placed_beyond_10m",
    "estimate_median",
    "estimate_rmse",
    "raw_median",
    "raw_rmse",
    "oracle_median",
    "oracle_rmse",
    "loops_scored",
    "loops_within_3m",
    "loops_within_5m",
    "loops_within_10m",
    "loops_median_m",
    "loops_inside_own_95",
    "trusted",
    "trust_gain",
    "fell_back",
    "seconds",
    "warnings",
    "version",
    "git_commit",
    "config_hash",
    "options_hash",
    "input_fingerprint",
    "backend",
    "host",
    "started_at",
    "finished_at",
];

fn provenance_fields(p: &Provenance) -> [String; 9] {
    [
        p.version.clone(),
        p.git_commit.clone(),
        p.config_hash.clone(),
        p.options_hash.clone(),
        p.input_fingerprint.clone(),
        p.backend.clone(),
        p.host.clone(),
        p.started_at.clone(),
        p.finished_at.clone(),
    ]
}

/// The summary as CSV, one row per dataset (empty fields where a figure does not apply).
pub fn csv(rows: &[Row]) -> String {
    let records = rows.iter().map(|r| {
        let mut rec: Vec<String> = vec![r.name.clone(), r.input.clone()];
        match &r.status {
            Status::Done(f) => {
                let c = &f.counts;
                rec.extend(["ok".into(), String::new()]);
                rec.extend(
                    [
                        c.users,
                        c.nodes,
                        c.fingerprint_loops,
                        c.turning_loops,
                        c.chain_links,
                        c.localized_walks,
                    ]
                    .map(|v| v.to_string()),
                );
                match placed_of(f) {
                    Some((k, n)) => rec.extend([k.to_string(), n.to_string()]),
                    None => rec.extend([String::new(), String::new()]),
                }
                let p = placed_score(f);
                let group = p.as_ref().and_then(|p| p.group);
                rec.extend([
                    group.map_or(String::new(), |g| g.1.to_string()),
                    group.map_or(String::new(), |g| g.0.to_string()),
                    figure(p.as_ref().map(|p| p.median)),
                    figure(p.as_ref().map(|p| p.p90)),
                    figure(p.as_ref().map(|p| p.beyond_10m)),
                ]);
                match &f.accuracy {
                    Some(a) => {
                        for e in [&a.estimate, a.raw(), &a.odometry_oracle_translation] {
                            let has = |v: f64| figure((e.count > 0).then_some(v));
                            rec.extend([has(e.median), has(e.rmse)]);
                        }
                    }
                    None => rec.extend(std::iter::repeat_n(String::new(), 6)),
                }
                match f.loop_precision.as_ref().and_then(|p| p.first()) {
                    Some(p) => rec.extend([
                        p.scored.to_string(),
                        figure(p.within_3m),
                        figure(p.within_5m),
                        figure(p.within_10m),
                        figure(p.median),
                        figure(p.inside_own_95),
                    ]),
                    None => rec.extend(std::iter::repeat_n(String::new(), 6)),
                }
                let trust = f.trust.as_ref();
                rec.extend([
                    trust
                        .and_then(|t| t.trusted)
                        .map_or(String::new(), |t| t.to_string()),
                    figure(trust.and_then(|t| t.gain())),
                    trust.map_or(String::new(), |t| t.fell_back.to_string()),
                ]);
                rec.extend([f.times.total.to_string(), f.warnings.len().to_string()]);
                rec.extend(provenance_fields(&f.provenance));
            }
            Status::Failed(f) => {
                rec.extend(["failed".into(), f.error.clone()]);
                rec.resize(CSV_HEADER.len() - 9, String::new());
                rec.extend(provenance_fields(&f.provenance));
            }
            Status::Missing => {
                rec.push("missing".into());
                rec.resize(CSV_HEADER.len(), String::new());
            }
        }
        rec
    });
    crate::io::output::csv_table(&CSV_HEADER, records)
}
