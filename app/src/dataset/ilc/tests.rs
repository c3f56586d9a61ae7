use super::*;
use std::io::Write;

#[test]
fn rotation_vector_heading_follows_android() {
    // Identity rotation: the phone's top points north, i.e. heading +y = pi/2.
    let h = heading_from_rotation_vector(0.0, 0.0, 0.0).unwrap();
    assert!((h - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    // Rotated 90 degrees counter-clockwise about z (top points west): azimuth -90, heading pi.
    let s = (std::f64::consts::FRAC_PI_4).sin();
    let h = heading_from_rotation_vector(0.0, 0.0, s).unwrap();
    assert!((h.abs() - std::f64::consts::PI).abs() < 1e-9, "{h}");
}

fn walk_text() -> String {
    [
        "#\tstartTime:1000",
        "#\tBrand:OPPO\tModel:PBCM10\tAndroidName:8.1.0",
        "1000\tTYPE_WAYPOINT\t1.0\t2.0",
        "1020\tTYPE_ACCELEROMETER\t0.1\t0.2\t9.8\t3",
        "1000\tTYPE_ACCELEROMETER\t0.0\t0.0\t9.8\t3",
        "1000\tTYPE_ROTATION_VECTOR\t0\t0\t0\t3",
        "3000\tTYPE_WIFI\tmy net\tAA:00:00:00:00:01\t-50\t2412\t2990",
        "3000\tTYPE_WIFI\tmy net\taa:00:00:00:00:01\t-60\t5180\t2995",
        "3000\tTYPE_WIFI\t\tAA:00:00:00:00:02\t-70\t2412\t900",
        "5000\tTYPE_WIFI\tx\tAA:00:00:00:00:01\t-55\t2412\t4990",
        "5000\tTYPE_WIFI\tx\tAA:00:00:00:00:03\t-65\t2412\t2990",
        "5000\tTYPE_BEACON\tuuid\t1\t2",
        "5000\tTYPE_ACCELEROMETER\tnan\t0\t9.8\t3",
        "6000\tTYPE_ACCELEROMETER\t1e308\t0\t9.8\t3",
        "6000\tTYPE_ROTATION_VECTOR\t3.0\t0\t0\t3",
        "9000\tTYPE_WAYPOINT\t5.0\t2.0",
    ]
    .join("\n")
}

#[test]
fn reads_a_walk_with_all_its_rules() {
    let dir = std::env::temp_dir().join(format!("rfslam-ilc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("walk.txt.gz");
    let mut gz = flate2::write::GzEncoder::new(
        std::fs::File::create(&file).unwrap(),
        flate2::Compression::default(),
    );
    gz.write_all(walk_text().as_bytes()).unwrap();
    gz.finish().unwrap();
    let ds = read_walks(std::slice::from_ref(&file), &dir, &IlcOptions::default()).unwrap();
    let u = &ds.users[0];
    assert_eq!(u.name, "walk");
    assert_eq!(u.device.as_deref(), Some("OPPO PBCM10"));
    assert!(ds.walks_start_apart);
    // Sorted streams.
    assert_eq!(
        u.accelerometer.iter().map(|a| a.t).collect::<Vec<_>>(),
        vec![1.0, 1.02]
    );
    assert_eq!(u.ground_truth.len(), 2);
    // Scan at 3 s: AP1 heard twice (merged to -50), AP2 last seen before the walk started (cached).
    // Scan at 5 s: AP3 last seen at 2.99 s, before the previous scan at 3 s (cached).
    assert_eq!(u.scans.len(), 2);
    assert_eq!(
        u.scans[0].readings,
        vec![Reading {
            bssid: 0,
            rss_dbm: -50.0
        }]
    );
    assert_eq!(
        u.scans[1].readings,
        vec![Reading {
            bssid: 0,
            rss_dbm: -55.0
        }]
    );
    assert!(
        ds.warnings
            .iter()
            .any(|w| w.contains("3 malformed line(s) (lines 13, 14, 15)")),
        "{:?}",
        ds.warnings
    );
    // Keeping cached entries keeps AP2 and AP3.
    let all = read_walks(
        std::slice::from_ref(&file),
        &dir,
        &IlcOptions { keep_cached: true },
    )
    .unwrap();
    assert_eq!(all.users[0].scans[0].readings.len(), 2);
    assert_eq!(all.users[0].scans[1].readings.len(), 2);
    // A truncated gzip is an error for that walk; a floor with one good walk still loads.
    let bytes = std::fs::read(&file).unwrap();
    let bad = dir.join("bad.txt.gz");
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let ds = read_walks(&[bad.clone(), file.clone()], &dir, &IlcOptions::default()).unwrap();
    assert_eq!(ds.users.len(), 1);
    assert!(
        ds.warnings
            .iter()
            .any(|w| w.contains("skipped walk") && w.contains("bad.txt.gz")),
        "{:?}",
        ds.warnings
    );
    assert!(read_walks(&[bad], &dir, &IlcOptions::default()).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn wifi_without_last_seen_is_judged_by_its_rss() {
    // An older logger's lines: no last_seen_ms (the first two scans), no frequency either (the last).
    let text = [
        "1000\tTYPE_ACCELEROMETER\t0.0\t0.0\t9.8\t3",
        "3000\tTYPE_WIFI\tnet\tAA:00:00:00:00:01\t-50\t2412",
        "3000\tTYPE_WIFI\tnet\tAA:00:00:00:00:01\t-61\t5180",
        "3000\tTYPE_WIFI\tnet\tAA:00:00:00:00:02\t-70\t2412",
        // AP1 again at -50 (one of its two bands' readings): a cached copy; AP2 moved: fresh.
        "5000\tTYPE_WIFI\tnet\taa:00:00:00:00:01\t-50\t2412",
        "5000\tTYPE_WIFI\tnet\tAA:00:00:00:00:02\t-68\t2412",
        // AP1 at -50 again, but the previous scan (as logged) had it too: cached; AP3 is new.
        "7000\tTYPE_WIFI\tnet\tAA:00:00:00:00:01\t-50",
        "7000\tTYPE_WIFI\tnet\tAA:00:00:00:00:03\t-80",
        // A last_seen column that is there but not a number is still malformed.
        "9000\tTYPE_WIFI\tnet\tAA:00:00:00:00:03\t-80\t2412\tsoon",
        // So is a frequency that is not a positive number of MHz.
        "9000\tTYPE_WIFI\tnet\tAA:00:00:00:00:03\t-80\tabc\t9000",
        "9000\tTYPE_WIFI\tnet\tAA:00:00:00:00:03\t-80\t-5\t9000",
    ]
    .join("\n");
    let dir = std::env::temp_dir().join(format!("rfslam-ilc-nols-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("old.txt");
    std::fs::write(&file, text).unwrap();
    let ds = read_walks(std::slice::from_ref(&file), &dir, &IlcOptions::default()).unwrap();
    let rss: Vec<Vec<f64>> = ds.users[0]
        .scans
        .iter()
        .map(|s| s.readings.iter().map(|r| r.rss_dbm).collect())
        .collect();
    assert_eq!(rss, vec![vec![-50.0, -70.0], vec![-68.0], vec![-80.0]]);
    let w = ds.warnings.join("\n");
    assert!(w.contains("7 WiFi entries without last_seen_ms"), "{w}");
    assert!(w.contains("3 malformed line(s) (lines 9, 10, 11)"), "{w}");
    // Keeping cached entries keeps every one (AP1's two bands in the first scan merged).
    let all = read_walks(
        std::slice::from_ref(&file),
        &dir,
        &IlcOptions { keep_cached: true },
    )
    .unwrap();
    let n: usize = all.users[0].scans.iter().map(|s| s.readings.len()).sum();
    assert_eq!(n, 6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_floor_rejects_endless_lines_twice_read_walks_and_two_truths_at_once() {
    let floor = std::env::temp_dir().join(format!("rfslam-ilc-floor-{}", std::process::id()));
    let dir = floor.join("path_data_files");
    std::fs::create_dir_all(&dir).unwrap();
    // One moment with two waypoints: the file's first is kept, with a warning.
    let text = walk_text() + "\n9000\tTYPE_WAYPOINT\t55.0\t2.0\n";
    std::fs::write(dir.join("a.txt"), &text).unwrap();
    let ds = read_floor(&floor, &IlcOptions::default()).unwrap();
    assert_eq!(ds.users[0].ground_truth.len(), 2);
    assert_eq!(ds.users[0].ground_truth[1].x, 5.0);
    assert!(
        (ds.warnings.iter()).any(|w| w.contains("dropped 1 waypoint(s) with a repeated time")),
        "{:?}",
        ds.warnings
    );
    // The same walk beside its gzip would be read as two walkers.
    std::fs::write(dir.join("a.txt.gz"), b"").unwrap();
    let e = read_floor(&floor, &IlcOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("a.txt") && e.contains("a.txt.gz") && e.contains("one walk twice"),
        "{e}"
    );
    std::fs::remove_file(dir.join("a.txt.gz")).unwrap();
    // A line of 100 kB (a gzip of zeros decompresses to gigabytes of one line): the walk is skipped,
    // its error names the line, and reading stops there.
    let long = walk_text() + "\n" + &"0".repeat(100_000) + "\n";
    std::fs::write(dir.join("b.txt"), long).unwrap();
    let ds = read_floor(&floor, &IlcOptions::default()).unwrap();
    assert_eq!(ds.users.len(), 1);
    assert!(
        (ds.warnings.iter()).any(|w| w.contains("b.txt:17: a line longer than 64 kB")),
        "{:?}",
        ds.warnings
    );
    std::fs::remove_dir_all(&floor).unwrap();
}
