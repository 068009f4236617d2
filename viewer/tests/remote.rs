//! Remote mode over loopback (127.0.0.1 only): good, corrupt, truncated,
//! reordered, repeated and lost packets.

mod common;

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use mimic_formats::Packet;
use mimic_tracker::convert::face_pose;
use mimic_tracker::model::imitation::FacePose;
use mimic_tracker::pipeline::TrackerParams;
use mimic_viewer::app::{Banner, Config, ViewerApp};
use mimic_viewer::remote::{packet_result, region_pose, Listener, PacketFilter};

fn packet(seq: u32, e: [f32; 2], x: f32) -> Packet {
    Packet {
        success: true,
        pose_valid: true,
        sequence: seq,
        timestamp: seq as f64 / 25.0,
        confidence: 0.9,
        pose: [x, 110.0, 40.0, 0.05],
        points: (0..38)
            .map(|i| [100.0 + i as f32, 100.0 + (i % 7) as f32 * 5.0])
            .collect(),
        expression: e.to_vec(),
        point_confidence: vec![230; 38],
    }
}

#[test]
fn region_pose_inverts_face_pose() {
    let params = TrackerParams::default();
    for fp in [
        FacePose {
            centre: [120.0, 80.0],
            scale: 35.0,
            roll: 0.2,
        },
        FacePose {
            centre: [-5.0, 300.0],
            scale: 120.0,
            roll: -1.3,
        },
    ] {
        let back = face_pose(&region_pose(&fp, &params).unwrap(), &params);
        assert!(
            (back.centre[0] - fp.centre[0]).abs() < 1e-9
                && (back.centre[1] - fp.centre[1]).abs() < 1e-9,
            "{back:?}"
        );
        assert!(
            (back.scale - fp.scale).abs() < 1e-9 && (back.roll - fp.roll).abs() < 1e-12,
            "{back:?}"
        );
    }
    assert!(region_pose(
        &FacePose {
            centre: [0.0, 0.0],
            scale: 0.0,
            roll: 0.0
        },
        &params
    )
    .is_none());
    assert!(region_pose(
        &FacePose {
            centre: [f64::NAN, 0.0],
            scale: 1.0,
            roll: 0.0
        },
        &params
    )
    .is_none());
    // A lost packet is an unsuccessful frame.
    let mut p = packet(1, [0.0, 0.0], 100.0);
    p.success = false;
    assert!(!packet_result(&p, &params).success);
    p.success = true;
    p.pose_valid = false;
    assert!(!packet_result(&p, &params).success);
}

#[test]
fn filter_counts_what_it_drops() {
    let mut f = PacketFilter::default();
    let good = |s| packet(s, [0.0, 0.0], 100.0).encode().unwrap();
    assert!(f.accept(&good(5)).is_some());
    assert!(f.accept(&good(6)).is_some());
    assert!(f.accept(&good(6)).is_none(), "repeated");
    assert!(f.accept(&good(4)).is_none(), "older");
    assert!(f.accept(&good(9)).is_some(), "a gap of two");
    let mut bad = good(10);
    bad[30] ^= 0x55;
    assert!(f.accept(&bad).is_none(), "corrupt");
    assert!(f.accept(&good(11)[..40]).is_none(), "truncated");
    assert!(f.accept(&[]).is_none(), "empty");
    assert!(f.accept(b"MIMC").is_none());
    // Sequence numbers wrap.
    let mut g = PacketFilter::default();
    assert!(g.accept(&good(u32::MAX)).is_some());
    assert!(g.accept(&good(0)).is_some());
    assert_eq!(g.stats.lost, 0);
    let s = &f.stats;
    assert_eq!(
        (
            s.received,
            s.accepted,
            s.stale,
            s.malformed,
            s.lost,
            s.restarts
        ),
        (9, 3, 2, 4, 2, 0),
        "{s:?}"
    );
    // A sender that starts again from 0 (far back) is followed.
    let mut h = PacketFilter::default();
    assert!(h.accept(&good(5000)).is_some());
    assert!(h.accept(&good(0)).is_some());
    assert!(h.accept(&good(1)).is_some());
    assert_eq!((h.stats.restarts, h.stats.stale, h.stats.lost), (1, 0, 0));
    assert!(s.last_error.is_some());
    assert_eq!(s.last_bytes, mimic_formats::packet::packet_len(38, 2));
}

#[test]
fn loopback_stream_drives_the_character() {
    let m = common::model();
    let character = common::character(&m, "alpha", "#202020");
    let listener = Listener::bind("127.0.0.1:0", None).unwrap();
    let addr = listener.local_addr;
    assert!(addr.ip().is_loopback());
    let config = Config {
        model: Some(m),
        character: Some(("alpha.json".into(), character)),
        frame_size: (360, 288),
        ..Config::default()
    };
    let mut app = ViewerApp::remote(listener, addr.to_string(), config);
    assert_eq!(app.banner, Banner::Waiting);
    let rest = app.character.as_ref().unwrap().shape().to_vec();

    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    tx.connect(addr).unwrap();
    let send = |b: &[u8]| {
        tx.send(b).unwrap();
    };
    send(&packet(1, [0.0, 0.0], 100.0).encode().unwrap());
    let mut corrupt = packet(2, [0.01, 0.0], 100.0).encode().unwrap();
    let n = corrupt.len();
    corrupt[n - 1] ^= 0xff;
    send(&corrupt);
    send(&packet(3, [0.02, 0.0], 100.0).encode().unwrap()[..50]);
    send(&vec![0u8; 70000 / 2]);
    send(&packet(4, [0.03, 0.01], 110.0).encode().unwrap());
    send(&packet(2, [0.0, 0.0], 100.0).encode().unwrap()); // late: older than 4
    send(&packet(4, [0.0, 0.0], 100.0).encode().unwrap()); // repeated
    send(&packet(7, [0.04, 0.01], 115.0).encode().unwrap()); // 5, 6 lost
                                                             // Garbage that starts like a packet.
    let mut fake = b"MIMC".to_vec();
    fake.extend_from_slice(&[1, 0, 3, 0, 8, 0, 0, 0]);
    fake.resize(200, 0xab);
    send(&fake);

    let start = Instant::now();
    loop {
        app.poll();
        let s = match &app.mode {
            mimic_viewer::app::Mode::Remote { stats, .. } => stats.clone(),
            _ => unreachable!(),
        };
        if s.received >= 9 {
            assert_eq!(s.accepted, 3, "{s:?}");
            assert_eq!(s.malformed, 4, "{s:?}");
            assert_eq!(s.stale, 2, "{s:?}");
            // 2 and 3 never arrived intact, 5 and 6 not at all.
            assert_eq!(s.lost, 4, "{s:?}");
            assert_eq!(s.last_bytes, 48 + 9 * 38 + 4 * 2);
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(10), "only {s:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(app.frames, 3);
    assert_eq!(app.banner, Banner::None);
    let now = app.character.as_ref().unwrap().shape().to_vec();
    let moved = rest
        .iter()
        .zip(&now)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 1.0,
        "the character follows the stream (moved {moved:.2} px)"
    );
    // And a frame drawn headless with the stream panel: no panic, sizes right.
    let ctx = egui::Context::default();
    let mut out = ctx.run_ui(egui::RawInput::default(), |ui| app.ui(ui));
    out.textures_delta.clear();
    assert_eq!(app.panel_size(), (360, 288));
}
