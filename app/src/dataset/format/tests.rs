use super::*;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("rfslam-format-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn round_trips_and_reports_bad_rows() {
    let root = tmp("rt");
    let u = root.join("alice");
    std::fs::create_dir_all(&u).unwrap();
    std::fs::write(
        u.join(WIFI),
        "t,bssid,rss_dbm\n2.0,AA:01,-60\n1.0,aa:02,-70\n1.0,AA:02,-65\n2.0,aa:02,-80\n",
    )
    .unwrap();
    std::fs::write(
        u.join(ODOMETRY),
        "t,x,y,theta\n0,0,0,0\n1,1,0,0.1\n1,1,0,0.1\n",
    )
    .unwrap();
    std::fs::write(u.join(HEADING), "t,heading\n0,7.0\n").unwrap();
    let ds = read_dataset(&root).unwrap();
    let a = &ds.users[0];
    assert_eq!(a.scans.len(), 2);
    assert_eq!(a.scans[0].t, 1.0);
    assert_eq!(
        a.scans[0].readings,
        vec![Reading {
            bssid: 1,
            rss_dbm: -65.0
        }]
    );
    assert_eq!(a.odometry.len(), 2);
    assert!((a.heading[0].heading - (7.0 - 2.0 * std::f64::consts::PI)).abs() < 1e-12);
    assert!(
        ds.warnings.iter().any(|w| w.contains("out of time order")),
        "{:?}",
        ds.warnings
    );
    assert!(
        ds.warnings.iter().any(|w| w.contains("dropped 1 odometry")),
        "{:?}",
        ds.warnings
    );
    let out = tmp("rt-out");
    write_dataset(&ds, &out).unwrap();
    let back = read_dataset(&out).unwrap();
    // Ids are assigned in reading order, so compare by name.
    let named = |d: &Dataset| -> Vec<(u64, String, f64)> {
        let mut v: Vec<_> = d.users[0]
            .scans
            .iter()
            .flat_map(|s| {
                s.readings
                    .iter()
                    .map(move |r| (s.t.to_bits(), d.bssids.name(r.bssid).to_string(), r.rss_dbm))
            })
            .collect();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v
    };
    assert_eq!(named(&back), named(&ds));
    assert_eq!(back.users[0].odometry, a.odometry);
    assert!(!back.walks_start_apart && !out.join(INFO).exists());
    // Walks that start apart say so in dataset.toml, and keep saying so when written again.
    let apart = Dataset {
        walks_start_apart: true,
        ..ds.clone()
    };
    let out2 = tmp("rt-apart");
    write_dataset(&apart, &out2).unwrap();
    assert!(read_dataset(&out2).unwrap().walks_start_apart);
    std::fs::write(out2.join(INFO), "# crowdsourced\nwalks_start_apart = 1\n").unwrap();
    let e = read_dataset(&out2).unwrap_err().to_string();
    assert!(e.contains("dataset.toml:2:"), "{e}");
    std::fs::remove_dir_all(&out2).unwrap();
    // The phone that recorded a log round-trips through user.toml; a bad key names file and line.
    let mut phone = ds.clone();
    phone.users[0].device = Some("OPPO \"PBCM10\"".into());
    let out3 = tmp("rt-device");
    write_dataset(&phone, &out3).unwrap();
    assert_eq!(
        read_dataset(&out3).unwrap().users[0].device.as_deref(),
        Some("OPPO \"PBCM10\"")
    );
    assert_eq!(back.users[0].device, None);
    std::fs::write(out3.join("alice").join(USER_INFO), "\nphone = \"x\"\n").unwrap();
    let e = read_dataset(&out3).unwrap_err().to_string();
    assert!(e.contains("user.toml:2:") && e.contains("phone"), "{e}");
    std::fs::remove_dir_all(&out3).unwrap();
    // Bad rows name file, line and problem.
    std::fs::write(u.join(ODOMETRY), "t,x,y,theta\n0,0,0,0\n1,NaN,0,0\n").unwrap();
    let e = read_dataset(&root).unwrap_err().to_string();
    assert!(e.contains("odometry.csv:3:") && e.contains("NaN"), "{e}");
    std::fs::write(u.join(ODOMETRY), "").unwrap();
    let e = read_dataset(&root).unwrap_err().to_string();
    assert!(
        e.contains("odometry.csv:1: the file is empty (it needs the header `t,x,y,theta`)"),
        "{e}"
    );
    std::fs::write(u.join(ODOMETRY), "t,x,y\n0,0,0\n").unwrap();
    let e = read_dataset(&root).unwrap_err().to_string();
    assert!(
        e.contains("odometry.csv:1:") && e.contains("header must be"),
        "{e}"
    );
    std::fs::write(u.join(ODOMETRY), "t,x,y,theta\n0,0,0\n").unwrap();
    let e = read_dataset(&root).unwrap_err().to_string();
    assert!(
        e.contains("odometry.csv:2: expected 4 columns (`t,x,y,theta`), found 3"),
        "{e}"
    );
    std::fs::write(u.join(ODOMETRY), "t,x,y,theta\n0,zero,0,0\n").unwrap();
    let e = read_dataset(&root).unwrap_err().to_string();
    assert!(
        e.contains("odometry.csv:2:") && e.contains("not a number"),
        "{e}"
    );
    // Headings in degrees are flagged.
    std::fs::write(u.join(ODOMETRY), "t,x,y,theta\n0,0,0,0\n").unwrap();
    std::fs::write(u.join(HEADING), "t,heading\n0,90\n1,180\n2,270\n").unwrap();
    let mut bt = BssidTable::default();
    let mut w = Vec::new();
    read_user(&u, &mut bt, &mut w).unwrap();
    assert!(
        w.iter()
            .any(|w| w.contains("3 of 3 headings exceed 2 pi") && w.contains("degrees")),
        "{w:?}"
    );
    std::fs::remove_file(u.join(HEADING)).unwrap();
    // Finite values outside what a phone can log are errors too, not garbage for later stages.
    std::fs::write(u.join(ODOMETRY), "t,x,y,theta\n0,0,0,0\n1,1e308,0,0\n").unwrap();
    let e = read_dataset(&root).unwrap_err().to_string();
    assert!(
        e.contains("odometry.csv:3: column x: 1e308 is beyond 1e6 m"),
        "{e}"
    );
    std::fs::write(u.join(ODOMETRY), "t,x,y,theta\n0,0,0,0\n").unwrap();
    std::fs::write(
        u.join(ACCELEROMETER),
        "t,ax,ay,az\n0,0,0,9.8\n0.02,0,-2e3,9.8\n",
    )
    .unwrap();
    let e = read_dataset(&root).unwrap_err().to_string();
    assert!(
        e.contains("accelerometer.csv:3: column ay: -2000 is beyond 1000 m/s^2"),
        "{e}"
    );
    std::fs::remove_file(u.join(ACCELEROMETER)).unwrap();
    std::fs::write(u.join(WIFI), "t,bssid,rss_dbm\n0,aa:01,5\n").unwrap();
    let e = read_dataset(&root).unwrap_err().to_string();
    assert!(
        e.contains("wifi.csv:2: column rss_dbm: 5 is outside"),
        "{e}"
    );
    std::fs::remove_dir_all(&root).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn empty_streams_unknown_files_and_repeated_truth_are_named() {
    let root = tmp("odd");
    let u = root.join("bob");
    std::fs::create_dir_all(&u).unwrap();
    std::fs::write(u.join(WIFI), "t,bssid,rss_dbm\n1.0,AA:01,-60\n").unwrap();
    std::fs::write(u.join(ODOMETRY), "t,x,y,theta\n").unwrap();
    std::fs::write(u.join("odometery.csv"), "t,x,y,theta\n0,0,0,0\n").unwrap();
    std::fs::write(u.join(GROUND_TRUTH), "t,x,y\n0,0,0\n0,50,0\n1,1,0\n").unwrap();
    let ds = read_dataset(&root).unwrap();
    let has = |s: &str| ds.warnings.iter().any(|w| w.contains(s));
    assert!(
        has("odometry.csv: no rows, read as absent"),
        "{:?}",
        ds.warnings
    );
    assert!(
        has("not read (the files a user folder holds"),
        "{:?}",
        ds.warnings
    );
    assert!(has("): odometery.csv"), "{:?}", ds.warnings);
    assert!(
        has("dropped 1 ground_truth row(s) repeating a time"),
        "{:?}",
        ds.warnings
    );
    let g = &ds.users[0].ground_truth;
    assert_eq!((g.len(), g[0].x), (2, 0.0));
    std::fs::remove_dir_all(&root).unwrap();
}
