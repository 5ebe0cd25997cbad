//! A secured site as `softmesh secure init` writes it, on two of the
//! project's own test hosts (network namespaces, see `hosts`; loopback
//! where they cannot be made): the router with mutual TLS and the roles'
//! access control and the fusion process on one, the simulated robot's
//! edge agent on the other, both clients of the router; in the test's own
//! namespace probes holding the edge, fusion and admin certificates, and a
//! Python viewer (eclipse-zenoh with the viewer's TLS config).
//!
//! - The denial matrix: for each role × {put raw, put fused, put truth,
//!   serve a queryable, subscribe to fused, query fused, declare a
//!   liveliness token}, the action takes effect exactly where the role
//!   allows it. Denied puts never reach the admin observer's subscriber,
//!   denied queries get no reply, a denied queryable is never asked, a
//!   denied token is never seen.
//! - Fused output stays right throughout: every pose of joint j1 the
//!   observer gets is a JointPose within the documented accuracy of the
//!   simulator's truth, and no forged payload ever arrives on it.
//! - A client without a certificate, with one of another CA, with an
//!   expired one, or over plain TCP cannot open a session; a peer with
//!   scouting on beside the router, and one pointed at its port over TCP,
//!   get none of the site's data.
//! - A config that says `secured = true` but is not is refused on start
//!   (exit 2) with what is missing.

mod hosts;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use softmesh_schema::codec::{decode_any, AnyMessage};
use softmesh_schema::{keys, FusedKind, KeyExpr};
use softmesh_tests::{bin, free_port, run, temp_file, unique_site, workspace};
use softmesh_transport::security::TlsFiles;
use softmesh_transport::{
    Discovery, PresenceWatch, Publisher, Query, QueryReply, Subscriber, Transport, ZenohMode,
    ZenohSettings, ZenohTransport,
};

/// Documented accuracy of a joint's position (README, "Accuracy").
const POSITION_M: f64 = 0.005;
/// How long a probe keeps trying an action before it counts as denied
/// (every action of a row is tried at once); far beyond what an allowed
/// one needs on a loaded 2-core machine.
const PROBE_WINDOW: Duration = Duration::from_secs(6);

/// The seven actions of the matrix, in its column order.
const ACTIONS: [&str; 7] = [
    "put raw",
    "put fused",
    "put truth",
    "serve queryable",
    "subscribe fused",
    "query fused",
    "declare liveliness",
];

/// What each role may do, per [`ACTIONS`] (README, "Security", roles).
fn allowed(role: &str) -> [bool; 7] {
    match role {
        "edge" => [true, false, false, false, false, false, true],
        "fusion" => [false, true, false, true, false, false, true],
        "viewer" => [false, false, false, false, true, true, false],
        "admin" => [true; 7],
        other => panic!("no role {other}"),
    }
}

/// The files `softmesh secure init` wrote for one site.
struct SiteFiles {
    dir: PathBuf,
    endpoint: String,
}

impl SiteFiles {
    fn init(site: &str, router: &str, port: u16, dir: &Path) -> SiteFiles {
        let out = run(
            &bin("softmesh"),
            &[
                "secure",
                "init",
                "--site",
                site,
                "--out",
                &dir.display().to_string(),
                "--router-address",
                router,
                "--port",
                &port.to_string(),
                "--node",
                "edge:sim",
                "--truth",
                "sim",
                "--node",
                "fusion:brain",
                "--node",
                "viewer:laptop",
                "--node",
                "admin:ops",
                "--node",
                "edge:edge-probe",
                "--node",
                "fusion:fusion-probe",
            ],
        );
        assert!(
            out.status.success(),
            "secure init: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        SiteFiles {
            dir: dir.to_owned(),
            endpoint: format!("tls/{router}:{port}"),
        }
    }

    /// Client settings with the certificate of `<role>-<node>`.
    fn client(&self, stem: &str) -> ZenohSettings {
        ZenohSettings {
            mode: ZenohMode::Client,
            connect: vec![self.endpoint.clone()],
            secured: true,
            tls: Some(TlsFiles {
                root_ca: self.dir.join("ca.pem"),
                cert: self.dir.join(format!("{stem}.pem")),
                key: self.dir.join(format!("{stem}.key")),
            }),
            ..ZenohSettings::default()
        }
    }
}

/// The admin's view of the site: it may see everything.
struct Observer {
    session: ZenohTransport,
    presence: softmesh_transport::zenoh_bus::ZenohPresenceWatch,
}

/// The probe keys of one role: `<category>/probe-<role>/...`.
struct ProbeKeys {
    raw: KeyExpr,
    fused: KeyExpr,
    truth: KeyExpr,
}

fn probe_keys(site: &str, role: &str) -> ProbeKeys {
    let device = format!("probe-{role}");
    ProbeKeys {
        raw: keys::raw(site, &device, "s").unwrap(),
        fused: keys::fused(site, &device, FusedKind::Pose).unwrap(),
        truth: keys::truth(site, &device, "pose").unwrap(),
    }
}

/// The observer's subscriptions to one role's probe puts.
struct PutWatch {
    subs: Vec<(Vec<u8>, softmesh_transport::zenoh_bus::ZenohSubscriber)>,
}

impl PutWatch {
    fn new(observer: &Observer, site: &str, role: &str) -> PutWatch {
        let k = probe_keys(site, role);
        let subs = [
            (k.raw, "put_raw"),
            (k.fused, "put_fused"),
            (k.truth, "put_truth"),
        ]
        .into_iter()
        .map(|(key, action)| {
            let marker = format!("probe:{role}:{action}").into_bytes();
            (marker, observer.session.subscriber(&key).unwrap())
        })
        .collect();
        PutWatch { subs }
    }

    /// Whether each put arrived (with its marker) within the window.
    fn arrived(&mut self) -> [bool; 3] {
        let deadline = Instant::now() + PROBE_WINDOW;
        let mut seen = [false; 3];
        while Instant::now() < deadline && !seen.iter().all(|s| *s) {
            for (i, (marker, sub)) in self.subs.iter_mut().enumerate() {
                while let Some(e) = sub.try_recv().unwrap() {
                    assert_eq!(&e.payload, marker, "only the probe puts here");
                    seen[i] = true;
                }
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        seen
    }
}

impl Observer {
    /// Whether the queryable on `key` answers the observer.
    fn asked(&self, key: &KeyExpr) -> bool {
        let deadline = Instant::now() + PROBE_WINDOW;
        while Instant::now() < deadline {
            let replies = self
                .session
                .get(key, "", Duration::from_millis(500))
                .unwrap();
            if !replies.answers.is_empty() {
                return true;
            }
        }
        false
    }

    /// Whether the token `key` is seen.
    fn sees_token(&self, key: &KeyExpr) -> bool {
        let deadline = Instant::now() + PROBE_WINDOW;
        while Instant::now() < deadline {
            if self.presence.present().iter().any(|k| k == key.as_str()) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        false
    }
}

/// One row of the matrix, the probe a Rust session holding `stem`'s
/// certificate (node `node` of role `role`).
fn probe_row(
    files: &SiteFiles,
    observer: &Observer,
    site: &str,
    role: &str,
    stem: &str,
    node: &str,
) -> [bool; 7] {
    let mut puts = PutWatch::new(observer, site, role);
    let probe = ZenohTransport::open(&files.client(stem))
        .unwrap_or_else(|e| panic!("{role} probe cannot connect: {e}"));
    let k = probe_keys(site, role);
    let token_key = keys::alive(site, "probehost", node, "probe").unwrap();
    let _token = probe.announce(&token_key).unwrap();
    let reply_key = k.fused.as_str().to_owned();
    let _server = probe
        .serve(&k.fused, move |_| {
            Ok(vec![QueryReply {
                key: reply_key.clone(),
                payload: b"probe".to_vec(),
                encoding: "text/plain".into(),
                age_ns: None,
            }])
        })
        .unwrap();
    let j1_pose = keys::fused(site, "j1", FusedKind::Pose).unwrap();
    let mut subscription = probe.subscriber(&j1_pose).unwrap();
    let publishers: Vec<_> = [
        (&k.raw, "put_raw"),
        (&k.fused, "put_fused"),
        (&k.truth, "put_truth"),
    ]
    .into_iter()
    .map(|(key, action)| {
        (
            probe.publisher(key, "application/octet-stream").unwrap(),
            format!("probe:{role}:{action}").into_bytes(),
        )
    })
    .collect();
    let forged = (!allowed(role)[1]).then(|| {
        probe
            .publisher(&j1_pose, "application/octet-stream")
            .unwrap()
    });
    // Puts go on while the other actions are tried, so a slow start of
    // the observer's subscriptions cannot make an allowed put look denied.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let putter = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                for (publisher, marker) in &publishers {
                    publisher.publish(marker).unwrap();
                }
                if let Some(f) = &forged {
                    f.publish(b"forged").unwrap();
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        })
    };
    // Every check waits up to the window, all at once: a denied action
    // costs one window per row, not one per action.
    let (subscribed, queried, served, token, [raw, fused, truth]) = std::thread::scope(|s| {
        let queried = s.spawn(|| {
            let deadline = Instant::now() + PROBE_WINDOW;
            while Instant::now() < deadline {
                let replies = probe.get(&j1_pose, "", Duration::from_millis(500)).unwrap();
                if !replies.answers.is_empty() {
                    return true;
                }
            }
            false
        });
        // The probe's own forged puts reach its own subscriber inside its
        // session: only the fusion process's poses count.
        let subscribed = s.spawn(|| received_real_pose(&mut subscription));
        let served = s.spawn(|| observer.asked(&k.fused));
        let token = s.spawn(|| observer.sees_token(&token_key));
        let puts = puts.arrived();
        let join = |h: std::thread::ScopedJoinHandle<'_, bool>| h.join().unwrap();
        (
            join(subscribed),
            join(queried),
            join(served),
            join(token),
            puts,
        )
    });
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    putter.join().unwrap();
    probe.close().unwrap();
    [raw, fused, truth, served, subscribed, queried, token]
}

/// Whether `subscription` gets a pose of the fusion process (not a
/// forged payload) within the window.
fn received_real_pose(subscription: &mut impl Subscriber) -> bool {
    let deadline = Instant::now() + PROBE_WINDOW;
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match subscription.recv_timeout(left).unwrap() {
            Some(e) if matches!(decode_any(&e.payload), Ok(AnyMessage::JointPose(_))) => {
                return true
            }
            Some(_) => continue,
            None => return false,
        }
    }
    false
}

/// The viewer's row: the Python client does every action, the observer
/// and the client's own report tell what took effect.
fn viewer_row(files: &SiteFiles, observer: &Observer, site: &str) -> [bool; 7] {
    let mut puts = PutWatch::new(observer, site, "viewer");
    let config = files.dir.join("viewer-laptop.json5");
    let script = workspace().join("tests/reference/secured_viewer.py");
    // The script holds its declarations this long; the observer's checks
    // below run at once, for one window.
    let hold_s = (PROBE_WINDOW.as_secs_f64() + 2.0).to_string();
    let child = std::process::Command::new(softmesh_tests::python::python3())
        .arg(&script)
        .args([
            config.display().to_string(),
            site.to_owned(),
            "laptop".into(),
            hold_s,
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("python3 is required: pip install -r tests/requirements.txt");
    let k = probe_keys(site, "viewer");
    let token_key = keys::alive(site, "probehost", "laptop", "probe").unwrap();
    let (served, token, [raw, fused, truth]) = std::thread::scope(|s| {
        let served = s.spawn(|| observer.asked(&k.fused));
        let token = s.spawn(|| observer.sees_token(&token_key));
        let puts = puts.arrived();
        (served.join().unwrap(), token.join().unwrap(), puts)
    });
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "secured_viewer.py failed ({:?}): {stderr}",
        out.status.code()
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("secured_viewer.py printed no report ({e}): {stderr}"));
    let subscribed = report["subscribed_fused"].as_u64().unwrap() > 0;
    let queried = report["query_replies"].as_u64().unwrap() > 0;
    [raw, fused, truth, served, subscribed, queried, token]
}

fn fusion_config(files: &SiteFiles) -> PathBuf {
    let path = files.dir.join("fusion-brain.toml");
    let mut text = std::fs::read_to_string(&path).unwrap();
    // Raw samples over the secured link, not shared memory (one host here).
    text = text.replace(
        "node = \"brain\"",
        "node = \"brain\"\ningest = \"zenoh\"\npublish_iceoryx2 = false",
    );
    text.push_str("\n[[engine.joints]]\ndevice = \"j1\"\n");
    let config = files.dir.join("fusion-test.toml");
    std::fs::write(&config, text).unwrap();
    config
}

/// Fused j1 poses and j1 truth as the observer heard them.
struct Accuracy {
    poses: softmesh_transport::zenoh_bus::ZenohSubscriber,
    truth: softmesh_transport::zenoh_bus::ZenohSubscriber,
    truth_seen: BTreeMap<u64, [f64; 3]>,
    checked: usize,
}

impl Accuracy {
    /// Reads everything received so far: every fused pose must be a
    /// JointPose within [`POSITION_M`] of the truth nearest in time.
    fn check(&mut self) {
        while let Some(e) = self.truth.try_recv().unwrap() {
            if let Ok(AnyMessage::JointPose(p)) = decode_any(&e.payload) {
                self.truth_seen.insert(p.stamp.timestamp_ns, p.position_m);
            }
        }
        while let Some(e) = self.poses.try_recv().unwrap() {
            let Ok(AnyMessage::JointPose(pose)) = decode_any(&e.payload) else {
                panic!(
                    "a forged or undecodable payload on {}: {:?}",
                    e.key, e.payload
                );
            };
            let t = pose.stamp.timestamp_ns;
            let nearest = self
                .truth_seen
                .range(t.saturating_sub(15_000_000)..=t + 15_000_000)
                .min_by_key(|(s, _)| s.abs_diff(t));
            if let Some((_, truth)) = nearest {
                let error = pose
                    .position_m
                    .iter()
                    .zip(truth)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(error < POSITION_M, "j1 pose off truth by {error} m");
                self.checked += 1;
            }
        }
    }
}

#[test]
fn a_secured_site_allows_each_role_exactly_its_actions_and_refuses_other_clients() {
    let site = unique_site("secured");
    let port = free_port();
    let dir = temp_file("x", "").with_file_name("site");
    let place = hosts::Placement::create();
    let router_addr = place.router_address();
    let files = SiteFiles::init(&site, router_addr, port, &dir);
    let _router = place.spawn_on_brain(
        "router",
        &bin("softmesh"),
        &[
            "router".into(),
            "--config".into(),
            dir.join("router.json5").display().to_string(),
        ],
    );
    let admin = files.client("admin-ops");
    // The router may take a moment to listen: the admin retries.
    let session = softmesh_tests::eventually(Duration::from_secs(30), || {
        ZenohTransport::open(&admin).ok()
    })
    .expect("the admin connects to the secured router");
    let presence = session
        .watch(&keys::alive_all(site.as_str()).unwrap(), |_| {})
        .unwrap();
    let observer = Observer { session, presence };
    let j1_pose = keys::fused(site.as_str(), "j1", FusedKind::Pose).unwrap();
    let mut accuracy = Accuracy {
        poses: observer.session.subscriber(&j1_pose).unwrap(),
        truth: observer
            .session
            .subscriber(&keys::truth(site.as_str(), "j1", "pose").unwrap())
            .unwrap(),
        truth_seen: BTreeMap::new(),
        checked: 0,
    };
    let _fusion = place.spawn_on_brain(
        "fusion",
        &bin("softmesh-fusion"),
        &[
            "--config".into(),
            fusion_config(&files).display().to_string(),
        ],
    );
    let _edge = place.spawn_on_robot(
        "edge",
        &bin("softmesh-edge"),
        &[
            "--config".into(),
            dir.join("edge-sim.toml").display().to_string(),
            "--sim".into(),
            "demo".into(),
            "--no-iceoryx2".into(),
        ],
    );
    // Fused output flows through the router before any probe runs.
    let flowing = softmesh_tests::eventually(Duration::from_secs(60), || {
        accuracy.check();
        (accuracy.checked > 20).then_some(())
    });
    assert!(
        flowing.is_some(),
        "no fused j1 pose through the secured router"
    );

    let mut matrix = BTreeMap::new();
    for (role, stem, node) in [
        ("edge", "edge-edge-probe", "edge-probe"),
        ("fusion", "fusion-fusion-probe", "fusion-probe"),
        ("admin", "admin-ops", "ops"),
    ] {
        matrix.insert(role, probe_row(&files, &observer, &site, role, stem, node));
        accuracy.check();
    }
    matrix.insert("viewer", viewer_row(&files, &observer, &site));
    accuracy.check();
    let mut wrong = Vec::new();
    for (role, got) in &matrix {
        for (i, action) in ACTIONS.iter().enumerate() {
            if got[i] != allowed(role)[i] {
                wrong.push(format!(
                    "{role} {action}: {} but the role {}",
                    if got[i] { "took effect" } else { "was denied" },
                    if allowed(role)[i] {
                        "allows it"
                    } else {
                        "denies it"
                    }
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "denial matrix:\n{}", wrong.join("\n"));

    // Clients the router must not admit.
    let other_ca = SiteFiles::init(&site, router_addr, port, &dir.with_file_name("other-site"));
    let expired_dir = dir.with_file_name("expired");
    std::fs::create_dir_all(&expired_dir).unwrap();
    let ca =
        softmesh_tools::secure::SiteCa::load(&dir.join("ca.pem"), &dir.join("ca.key")).unwrap();
    let expired = ca.issue_node("viewer.laptop", &site, -1).unwrap();
    std::fs::write(expired_dir.join("viewer-laptop.pem"), expired.cert_pem).unwrap();
    std::fs::write(expired_dir.join("viewer-laptop.key"), expired.key_pem).unwrap();
    std::fs::copy(dir.join("ca.pem"), expired_dir.join("ca.pem")).unwrap();
    let expired_files = SiteFiles {
        dir: expired_dir,
        endpoint: files.endpoint.clone(),
    };
    // A TLS client config that trusts the site's CA, with or without a
    // client certificate: with one it is admitted (so the file is right),
    // without one it must not be.
    let tls_client = |cert: &str| {
        let config = temp_file(
            "tls-client.json5",
            &format!(
                r#"{{ mode: "client", connect: {{ endpoints: ["{}"] }},
                     scouting: {{ multicast: {{ enabled: false }} }},
                     transport: {{ link: {{ tls: {{ root_ca_certificate: "{}"{cert} }} }} }} }}"#,
                files.endpoint,
                dir.join("ca.pem").display()
            ),
        );
        ZenohSettings {
            mode: ZenohMode::Client,
            config_file: Some(config),
            ..ZenohSettings::default()
        }
    };
    let with_cert = format!(
        r#", enable_mtls: true, connect_certificate: "{}", connect_private_key: "{}""#,
        dir.join("viewer-laptop.pem").display(),
        dir.join("viewer-laptop.key").display()
    );
    ZenohTransport::open(&tls_client(&with_cert))
        .expect("the hand-written TLS client config with the viewer's certificate connects")
        .close()
        .unwrap();
    let refused: [(&str, ZenohSettings); 4] = [
        ("another CA's certificate", other_ca.client("viewer-laptop")),
        (
            "an expired certificate",
            expired_files.client("viewer-laptop"),
        ),
        ("no certificate", tls_client("")),
        (
            "plain TCP",
            ZenohSettings {
                mode: ZenohMode::Client,
                connect: vec![format!("tcp/{router_addr}:{port}")],
                ..ZenohSettings::default()
            },
        ),
    ];
    for (what, settings) in refused {
        match ZenohTransport::open(&settings) {
            Ok(_) => panic!("a client with {what} opened a session with the secured router"),
            // Refused by the router, not by its own config.
            Err(e) => {
                let e = e.to_string();
                assert!(
                    !e.contains("zenoh setting") && !e.contains("config file"),
                    "{what}: {e}"
                );
                eprintln!("a client with {what}: {e}");
            }
        }
    }
    // A peer with scouting on beside the router meets nothing (the router
    // does not scout, every node is a client that listens on nothing)...
    let mut beside = place.spawn_on_brain(
        "scouting peer",
        &bin("softmesh"),
        &[
            "watch".into(),
            format!("softmesh/{site}/**"),
            "--json".into(),
            "--zenoh-scouting".into(),
            "--duration".into(),
            PROBE_WINDOW.as_secs_f64().to_string(),
        ],
    );
    // ...and neither does one pointed at the router's port over TCP.
    let peer = ZenohTransport::open(&ZenohSettings {
        connect: vec![format!("tcp/{router_addr}:{port}")],
        listen: vec![format!("tcp/127.0.0.1:{}", free_port())],
        multicast_scouting: true,
        ..ZenohSettings::default()
    })
    .expect("a peer opens on its own");
    let mut peer_sub = peer
        .subscriber(&keys::fused_all(site.as_str()).unwrap())
        .unwrap();
    assert!(
        peer_sub.recv_timeout(PROBE_WINDOW).unwrap().is_none(),
        "a peer connecting to the router over TCP got the site's fused data"
    );
    let status = beside.wait(PROBE_WINDOW * 10);
    let log = beside.log();
    assert!(
        status.is_some_and(|s| s.success()),
        "the scouting peer ran: {status:?}\n{log}"
    );
    // `--json` prints one line per message, then the count.
    assert!(
        !log.lines().any(|l| l.starts_with('{')) && log.contains("\n0 messages"),
        "a scouting peer beside the router got the site's data:\n{log}"
    );
    accuracy.check();
    assert!(accuracy.checked > 20);
}

#[test]
fn a_node_that_says_secured_but_is_not_refuses_to_start_and_says_what_is_missing() {
    let site = unique_site("unsecured");
    let config = temp_file(
        "fusion.toml",
        &format!(
            "[zenoh]\nsecured = true\nmode = \"peer\"\nconnect = [\"tcp/127.0.0.1:7447\"]\n\
             multicast_scouting = true\n[engine]\nsite = \"{site}\"\n[[engine.joints]]\ndevice = \"j1\"\n"
        ),
    );
    let out = run(
        &bin("softmesh-fusion"),
        &["--config", &config.display().to_string(), "--check-config"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    for gap in [
        "mode = \"client\"",
        "tcp/127.0.0.1:7447 is not TLS",
        "scouting",
        "[zenoh.tls]",
    ] {
        assert!(stderr.contains(gap), "the error names {gap:?}: {stderr}");
    }
    let edge = temp_file("edge.toml", "[zenoh]\nsecured = true\nmode = \"client\"\n");
    let out = run(
        &bin("softmesh-edge"),
        &[
            "--config",
            &edge.display().to_string(),
            "--sim",
            "demo",
            "--check-config",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no connect endpoint"), "{stderr}");

    // Another node's certificate: the router would grant the wrong rights.
    let dir = temp_file("x", "").with_file_name("site");
    SiteFiles::init(&site, "127.0.0.1", free_port(), &dir);
    let fusion = std::fs::read_to_string(dir.join("fusion-brain.toml"))
        .unwrap()
        .replace("node = \"brain\"", "node = \"other\"")
        + "[[engine.joints]]\ndevice = \"j1\"\n";
    let config = dir.join("fusion-other.toml");
    std::fs::write(&config, fusion).unwrap();
    let out = run(
        &bin("softmesh-fusion"),
        &["--config", &config.display().to_string(), "--check-config"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("is for fusion.brain, not this node's fusion.other"),
        "{stderr}"
    );
    let edge = dir.join("edge-sim.toml");
    let out = run(
        &bin("softmesh-edge"),
        &[
            "--config",
            &edge.display().to_string(),
            "--sim",
            "demo",
            "--check-config",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run(
        &bin("softmesh-edge"),
        &[
            "--config",
            &edge.display().to_string(),
            "--node",
            "brain",
            "--sim",
            "demo",
            "--check-config",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("not this node's edge.brain"), "{stderr}");
}
