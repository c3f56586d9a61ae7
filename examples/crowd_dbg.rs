use rfslam::config::{Config, MotionSource};
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::simulate::{simulate, SimConfig};
fn main() {
    let users: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(100);
    let t = std::time::Instant::now();
    let ds = simulate(&SimConfig { users, duration: 1000.0, access_points: 1700, tx_power: -48.0, ..Default::default() });
    let readings: usize = ds.users.iter().flat_map(|u| &u.scans).map(|s| s.readings.len()).sum();
    let n70: usize = ds.users.iter().flat_map(|u| &u.scans).map(|s| s.readings.iter().filter(|r| r.rss_dbm >= -70.0).count()).sum();
    println!("sim {:.2}s scans {} APs/scan {:.1} (>= -70: {:.1})", t.elapsed().as_secs_f64(), ds.num_scans(), readings as f64 / ds.num_scans() as f64, n70 as f64 / ds.num_scans() as f64);
    let mut cfg = Config::default();
    cfg.motion.source = MotionSource::Tango;
    cfg.solver.backend = "rust".into(); cfg.solver.threads = 2;
    let r = run(&ds, &PipelineOptions { config: cfg, ..Default::default() }).unwrap();
    let a = r.accuracy.unwrap();
    let mut g = r.graph.clone(); g.set_poses(&r.graph.poses()); rfslam::io::write_g2o(&g, std::path::Path::new("/tmp/crowd.g2o")).unwrap();
    let s = &r.solution.summary; println!("iters {} linear {:.1}s jac {:.1}s pre {:.1}s", s.iterations, s.timings.linear_solver_seconds, s.timings.jacobian_evaluation_seconds, s.timings.preprocess_seconds);
    println!("est {:.2} odo {:.2} | loops {} | {:?} | peak rss {:?} MB", a.estimate.mean, a.odometry.mean, r.loops.len(), r.times, rfslam::report::peak_rss_bytes().map(|b| b / 1_000_000));
}
