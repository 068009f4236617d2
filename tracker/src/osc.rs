//! FaceOSC-compatible OSC output (formats/SPEC.md, "OSC output"): what a frame's
//! tracked points say in FaceOSC's addresses and units, and mimic's own extras
//! under `/mimic/…`, as one OSC bundle per frame.
//!
//! Pure computation: [`FaceOscMap::frame`] turns points into FaceOSC's pose and
//! gestures, [`bundle`] into OSC messages, [`encode`] into bytes. Sending them is
//! `sink::OscSender`'s.
//!
//! FaceOSC (Kyle McDonald's, on Jason Saragih's FaceTracker) measures its gestures
//! between points of its 66-point model in the model's own frame, where the face
//! has the mean shape's size whatever its size in the image. mimic tracks a 2D
//! shape, so the frame here is the 2D one the eyes give: the eye centres' distance
//! fixes the scale (FaceTracker's mean shape has them [`EYE_DISTANCE`] units
//! apart), their line the roll, and a gesture is an image distance divided by the
//! scale. A neutral face then reads about what FaceOSC reads for it (mouth width
//! some 14.5, eye openness some 2.9, jaw some 21.6).

use mimic_formats::Scheme;
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};

/// FaceOSC's port, the one its templates listen on.
pub const DEFAULT_PORT: u16 = 8338;

/// Distance between the eye centres (the means of iBUG points 36–41 and 42–47)
/// in FaceTracker's mean shape (`face2.tracker`, x and y): FaceOSC's unit of
/// length, so that gestures come out in its units.
pub const EYE_DISTANCE: f64 = 17.42;

/// How far below the eye centres' midpoint, along the face's vertical, FaceTracker's
/// mean shape has its origin (the point `/pose/position` reports), in its units.
pub const ORIGIN_BELOW_EYES: f64 = 10.83;

/// FaceOSC's 66 points as iBUG-68 indices: iBUG-68 without the two inner mouth
/// corners 60 and 64 (ofxFaceTracker's inner mouth is `48, 60, 61, 62, 54, 63, 64,
/// 65` in its own numbering, the outer corners standing in for the inner ones).
pub const FACEOSC66: [usize; 66] = {
    let mut a = [0usize; 66];
    let mut i = 0;
    let mut k = 0;
    while i < 68 {
        if i != 60 && i != 64 {
            a[k] = i;
            k += 1;
        }
        i += 1;
    }
    a
};

/// FaceOSC's eight gestures: address and the two points measured between, as
/// iBUG-68 indices (ofxFaceTracker's `getGesture`, its 66-point indices 61 and 64
/// of the mouth's height being iBUG's 62 and 66).
pub const GESTURES: [(&str, usize, usize); 8] = [
    ("/gesture/mouth/width", 48, 54),
    ("/gesture/mouth/height", 62, 66),
    ("/gesture/eyebrow/left", 38, 20),
    ("/gesture/eyebrow/right", 43, 23),
    ("/gesture/eye/left", 38, 41),
    ("/gesture/eye/right", 43, 46),
    ("/gesture/jaw", 33, 8),
    ("/gesture/nostrils", 31, 35),
];

/// Where an iBUG-68 position lies in a scheme's points: the mean of these
/// scheme points.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Spot(Vec<usize>);

impl Spot {
    fn at(&self, points: &[[f64; 2]]) -> Option<[f64; 2]> {
        let mut s = [0.0, 0.0];
        for &i in &self.0 {
            let p = points.get(i)?;
            s[0] += p[0];
            s[1] += p[1];
        }
        let n = self.0.len() as f64;
        Some([s[0] / n, s[1] / n])
    }
}

/// The scheme points whose correspondence is exactly the iBUG set `set`.
fn exact(scheme: &Scheme, set: &[usize]) -> Option<Spot> {
    let mut want = set.to_vec();
    want.sort_unstable();
    scheme
        .points
        .iter()
        .position(|p| {
            p.ibug68.as_ref().is_some_and(|c| {
                let mut c = c.clone();
                c.sort_unstable();
                c.dedup();
                c == want
            })
        })
        .map(|i| Spot(vec![i]))
}

/// Where iBUG point `i` lies in `scheme` (SPEC "OSC output"): the scheme point that
/// is `i` alone; else the one with the fewest iBUG points among those containing
/// `i`; else the midpoint of `i − 1` and `i + 1` where both are points of their own.
fn locate_one(scheme: &Scheme, i: usize) -> Option<Spot> {
    if let Some(s) = exact(scheme, &[i]) {
        return Some(s);
    }
    let containing = scheme
        .points
        .iter()
        .enumerate()
        .filter_map(|(k, p)| {
            let c = p.ibug68.as_ref()?;
            c.contains(&i).then_some((c.len(), k))
        })
        .min();
    if let Some((_, k)) = containing {
        return Some(Spot(vec![k]));
    }
    let (a, b) = (
        exact(scheme, &[i.checked_sub(1)?])?,
        exact(scheme, &[i + 1])?,
    );
    Some(Spot(vec![a.0[0], b.0[0]]))
}

/// Where the centroid of the iBUG points `set` lies: a scheme point that is that
/// centroid, else the mean of the points that are each of them alone.
fn locate_mean(scheme: &Scheme, set: &[usize]) -> Option<Spot> {
    if let Some(s) = exact(scheme, set) {
        return Some(s);
    }
    let mut all = vec![];
    for &i in set {
        all.push(exact(scheme, &[i])?.0[0]);
    }
    Some(Spot(all))
}

/// FaceOSC's head pose, from the eyes (SPEC "OSC output").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceOscPose {
    /// `/pose/position`: the face's origin in the image, pixels.
    pub position: [f64; 2],
    /// `/pose/scale`: image pixels per FaceOSC unit.
    pub scale: f64,
    /// `/pose/orientation`: pitch, yaw, roll in radians; roll clockwise in the
    /// image. A 2D tracker sees no pitch or yaw: they are 0.
    pub orientation: [f64; 3],
}

/// One frame in FaceOSC's terms.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceOscFrame {
    pub found: bool,
    /// None when lost, or when the scheme has no eyes FaceOSC's way.
    pub pose: Option<FaceOscPose>,
    /// The gestures the scheme can measure, in [`GESTURES`] order, FaceOSC units.
    pub gestures: Vec<(&'static str, f64)>,
    /// `/raw`: the points in FaceOSC's 66-point order where the scheme has them
    /// all, else in the scheme's order; source pixels. Empty when lost.
    pub raw: Vec<[f64; 2]>,
}

/// A scheme's points in FaceOSC's terms, worked out once.
#[derive(Clone, Debug)]
pub struct FaceOscMap {
    n: usize,
    eyes: Option<(Spot, Spot)>,
    gestures: Vec<(&'static str, Spot, Spot)>,
    /// Scheme point indices in FaceOSC's order, when it has all 66.
    raw66: Option<Vec<usize>>,
}

impl FaceOscMap {
    pub fn new(scheme: &Scheme) -> FaceOscMap {
        let right: Vec<usize> = (36..42).collect();
        let left: Vec<usize> = (42..48).collect();
        let eyes = locate_mean(scheme, &right).zip(locate_mean(scheme, &left));
        let gestures = GESTURES
            .iter()
            .filter_map(|&(addr, a, b)| {
                Some((addr, locate_one(scheme, a)?, locate_one(scheme, b)?))
            })
            .collect();
        let raw66 = FACEOSC66
            .iter()
            .map(|&i| exact(scheme, &[i]).map(|s| s.0[0]))
            .collect();
        FaceOscMap {
            n: scheme.points.len(),
            eyes,
            gestures,
            raw66,
        }
    }

    /// Whether `/raw` is in FaceOSC's 66-point order (else the scheme's own).
    pub fn raw_is_faceosc66(&self) -> bool {
        self.raw66.is_some()
    }

    /// The addresses of the gestures this scheme can measure.
    pub fn gesture_addresses(&self) -> Vec<&'static str> {
        self.gestures.iter().map(|g| g.0).collect()
    }

    /// FaceOSC's pose from the eye centres: scale = their distance over
    /// [`EYE_DISTANCE`], roll = their line's angle, position = [`ORIGIN_BELOW_EYES`]
    /// units below their midpoint, square to that line. None without eyes, or with
    /// both eyes on one spot.
    pub fn pose(&self, points: &[[f64; 2]]) -> Option<FaceOscPose> {
        let (r, l) = self.eyes.as_ref()?;
        let (r, l) = (r.at(points)?, l.at(points)?);
        let (dx, dy) = (l[0] - r[0], l[1] - r[1]);
        let d = dx.hypot(dy);
        if !(d.is_finite() && d > 1e-9) {
            return None;
        }
        let scale = d / EYE_DISTANCE;
        let roll = dy.atan2(dx);
        // The face's "down", square to the eye line (the image's y is down).
        let down = [-roll.sin(), roll.cos()];
        let below = ORIGIN_BELOW_EYES * scale;
        Some(FaceOscPose {
            position: [
                0.5 * (r[0] + l[0]) + below * down[0],
                0.5 * (r[1] + l[1]) + below * down[1],
            ],
            scale,
            orientation: [0.0, 0.0, roll],
        })
    }

    /// One frame: `points` in the scheme's order (image pixels), `found` whether a
    /// face is tracked. Lost, or points of another scheme: found or not, nothing
    /// but `found` (FaceOSC sends `/found 0` alone).
    pub fn frame(&self, points: &[[f64; 2]], found: bool) -> FaceOscFrame {
        let lost = FaceOscFrame {
            found,
            pose: None,
            gestures: vec![],
            raw: vec![],
        };
        if !found || points.len() != self.n {
            return lost;
        }
        let pose = self.pose(points);
        let gestures = match pose {
            Some(p) => self
                .gestures
                .iter()
                .filter_map(|(addr, a, b)| {
                    let (a, b) = (a.at(points)?, b.at(points)?);
                    Some((*addr, (a[0] - b[0]).hypot(a[1] - b[1]) / p.scale))
                })
                .collect(),
            None => vec![],
        };
        let raw = match &self.raw66 {
            Some(order) => order.iter().map(|&i| points[i]).collect(),
            None => points.to_vec(),
        };
        FaceOscFrame {
            found,
            pose,
            gestures,
            raw,
        }
    }
}

/// mimic's own addresses beside FaceOSC's.
#[derive(Clone, Copy, Debug, Default)]
pub struct Extras<'a> {
    /// `/mimic/e`: the expression coefficients (sent only while found).
    pub e: Option<&'a [f64]>,
    /// `/mimic/confidence`: the frame's overall confidence, [0, 1].
    pub confidence: f64,
    /// `/mimic/character`: the character's landmarks (x, y pairs for a 2D
    /// character, x, y, z for a 3D one), when a character is imitated.
    pub character: Option<&'a [f64]>,
}

fn floats(v: impl IntoIterator<Item = f64>) -> Vec<OscType> {
    v.into_iter().map(|x| OscType::Float(x as f32)).collect()
}

fn message(addr: &str, args: Vec<OscType>) -> OscPacket {
    OscPacket::Message(OscMessage {
        addr: addr.to_string(),
        args,
    })
}

/// The frame's bundle: FaceOSC's messages in FaceOSC's order (`/found`, the pose,
/// the gestures, `/raw`), then mimic's. Its time tag is "immediately", as
/// FaceOSC's (ofxOsc's) are.
pub fn bundle(frame: &FaceOscFrame, extras: &Extras) -> OscPacket {
    let mut content = vec![message("/found", vec![OscType::Int(frame.found as i32)])];
    if let Some(p) = &frame.pose {
        content.push(message("/pose/position", floats(p.position)));
        content.push(message("/pose/scale", floats([p.scale])));
        content.push(message("/pose/orientation", floats(p.orientation)));
    }
    for (addr, v) in &frame.gestures {
        content.push(message(addr, floats([*v])));
    }
    if !frame.raw.is_empty() {
        content.push(message("/raw", floats(frame.raw.iter().flatten().copied())));
    }
    if let (true, Some(e)) = (frame.found, extras.e) {
        content.push(message("/mimic/e", floats(e.iter().copied())));
    }
    content.push(message("/mimic/confidence", floats([extras.confidence])));
    if let Some(c) = extras.character {
        content.push(message("/mimic/character", floats(c.iter().copied())));
    }
    OscPacket::Bundle(OscBundle {
        timetag: OscTime::from((0, 1)),
        content,
    })
}

/// The bundle's bytes, one UDP datagram.
pub fn encode(packet: &OscPacket) -> Result<Vec<u8>, String> {
    rosc::encoder::encode(packet).map_err(|e| format!("OSC: {e}"))
}

/// A tracked frame's datagram: its points, success, e and confidence, and the
/// character's shape if one is imitated.
pub fn frame_datagram(
    map: &FaceOscMap,
    result: &crate::pipeline::FrameResult,
    character: Option<&[f64]>,
) -> Result<Vec<u8>, String> {
    let frame = map.frame(&result.points, result.success);
    let extras = Extras {
        e: result.e.as_deref(),
        confidence: result.confidence as f64,
        character,
    };
    encode(&bundle(&frame, &extras))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rosc::decoder::decode_udp;

    /// A frontal iBUG-68 face: eyes level, `eye` pixels between the eye centres,
    /// `mouth` pixels wide, `open` pixels between the inner lips, centred at `c`.
    fn face68(c: [f64; 2], eye: f64, mouth: f64, open: f64) -> Vec<[f64; 2]> {
        let u = eye / EYE_DISTANCE;
        let mut p = vec![[0.0; 2]; 68];
        for (k, q) in p.iter_mut().enumerate().take(17) {
            let a = std::f64::consts::PI * (k as f64 / 16.0);
            *q = [-20.0 * a.cos(), 2.0 + 20.0 * a.sin()];
        }
        for k in 0..5 {
            p[17 + k] = [-15.0 + 2.5 * k as f64, -16.0];
            p[22 + k] = [5.0 + 2.5 * k as f64, -16.0];
        }
        for k in 0..4 {
            p[27 + k] = [0.0, -9.0 + 3.0 * k as f64];
        }
        for k in 0..5 {
            p[31 + k] = [-3.5 + 1.75 * k as f64, 4.0];
        }
        // Eyes: a hexagon each, centred 8.71 units either side.
        for (base, cx) in [(36, -8.71), (42, 8.71)] {
            let ring = [
                [-2.5, 0.0],
                [-1.0, -1.5],
                [1.0, -1.5],
                [2.5, 0.0],
                [1.0, 1.5],
                [-1.0, 1.5],
            ];
            for (k, r) in ring.iter().enumerate() {
                p[base + k] = [cx + r[0], -10.0 + r[1]];
            }
        }
        let (w, h) = (mouth / u / 2.0, open / u / 2.0);
        for k in 0..12 {
            let a = std::f64::consts::TAU * k as f64 / 12.0;
            p[48 + k] = [-w * a.cos(), 12.0 - 2.0 * a.sin()];
        }
        for k in 0..8 {
            let a = std::f64::consts::TAU * k as f64 / 8.0;
            p[60 + k] = [-0.7 * w * a.cos(), 12.0 - h * a.sin()];
        }
        p.iter()
            .map(|q| [c[0] + u * q[0], c[1] + u * q[1]])
            .collect()
    }

    fn to_scheme(scheme: &Scheme, p68: &[[f64; 2]]) -> Vec<[f64; 2]> {
        scheme
            .points
            .iter()
            .map(|sp| {
                let c = sp.ibug68.as_ref().unwrap();
                let n = c.len() as f64;
                let s = c
                    .iter()
                    .fold([0.0, 0.0], |a, &i| [a[0] + p68[i][0], a[1] + p68[i][1]]);
                [s[0] / n, s[1] / n]
            })
            .collect()
    }

    fn gesture(f: &FaceOscFrame, addr: &str) -> f64 {
        f.gestures.iter().find(|g| g.0 == addr).unwrap().1
    }

    fn rotate(p: &[[f64; 2]], about: [f64; 2], a: f64) -> Vec<[f64; 2]> {
        let (s, c) = a.sin_cos();
        p.iter()
            .map(|q| {
                let (x, y) = (q[0] - about[0], q[1] - about[1]);
                [about[0] + c * x - s * y, about[1] + s * x + c * y]
            })
            .collect()
    }

    #[test]
    fn faceosc66_is_ibug68_less_the_inner_mouth_corners() {
        assert_eq!(FACEOSC66.len(), 66);
        assert_eq!(&FACEOSC66[..60], &(0..60).collect::<Vec<_>>()[..]);
        assert_eq!(&FACEOSC66[60..], &[61, 62, 63, 65, 66, 67]);
    }

    #[test]
    fn both_builtin_schemes_give_every_gesture_and_ibug68_the_66_order() {
        for name in ["paper38", "ibug68"] {
            let s = Scheme::builtin(name).unwrap();
            let map = FaceOscMap::new(&s);
            assert_eq!(map.gesture_addresses().len(), 8, "{name}");
            assert_eq!(map.raw_is_faceosc66(), name == "ibug68", "{name}");
            let f = map.frame(
                &to_scheme(&s, &face68([200.0, 150.0], 80.0, 60.0, 10.0)),
                true,
            );
            assert_eq!(f.raw.len(), if name == "ibug68" { 66 } else { 38 });
            assert!(f.pose.is_some());
        }
    }

    #[test]
    fn a_neutral_face_reads_in_faceosc_units_and_pose() {
        let s = Scheme::ibug68();
        let map = FaceOscMap::new(&s);
        let p = face68([320.0, 240.0], 87.1, 72.5, 5.0);
        let f = map.frame(&p, true);
        let pose = f.pose.unwrap();
        assert!((pose.scale - 5.0).abs() < 1e-9, "{pose:?}");
        assert_eq!(pose.orientation, [0.0, 0.0, 0.0]);
        // The eyes are 10 units above the centre; the origin 10.83 below them.
        assert!((pose.position[0] - 320.0).abs() < 1e-9);
        assert!((pose.position[1] - (240.0 + 5.0 * (ORIGIN_BELOW_EYES - 10.0))).abs() < 1e-9);
        // 72.5 px over 5 px a unit: 14.5 units, FaceOSC's mouth width for its mean face.
        assert!((gesture(&f, "/gesture/mouth/width") - 14.5).abs() < 1e-9);
        assert!((gesture(&f, "/gesture/mouth/height") - 1.0).abs() < 1e-9);
        assert!((gesture(&f, "/gesture/nostrils") - 7.0).abs() < 1e-9);
    }

    #[test]
    fn a_wider_or_more_open_mouth_reads_larger_and_nothing_else_moves() {
        let s = Scheme::builtin("paper38").unwrap();
        let map = FaceOscMap::new(&s);
        let at = |mouth: f64, open: f64| {
            map.frame(
                &to_scheme(&s, &face68([200.0, 160.0], 80.0, mouth, open)),
                true,
            )
        };
        let (a, wide, open) = (at(50.0, 4.0), at(70.0, 4.0), at(50.0, 20.0));
        assert!(gesture(&wide, "/gesture/mouth/width") > gesture(&a, "/gesture/mouth/width") + 3.0);
        assert!(
            gesture(&open, "/gesture/mouth/height") > gesture(&a, "/gesture/mouth/height") + 3.0
        );
        for g in [
            "/gesture/eye/left",
            "/gesture/eyebrow/right",
            "/gesture/nostrils",
            "/gesture/jaw",
        ] {
            assert!((gesture(&wide, g) - gesture(&a, g)).abs() < 1e-9, "{g}");
        }
        assert_eq!(wide.pose, a.pose);
    }

    #[test]
    fn gestures_do_not_change_with_the_face_s_size_position_or_roll() {
        for name in ["paper38", "ibug68"] {
            let s = Scheme::builtin(name).unwrap();
            let map = FaceOscMap::new(&s);
            let small = map.frame(
                &to_scheme(&s, &face68([100.0, 100.0], 40.0, 30.0, 6.0)),
                true,
            );
            let big68 = face68([400.0, 300.0], 120.0, 90.0, 18.0);
            let turned = rotate(&big68, [400.0, 300.0], 0.3);
            let big = map.frame(&to_scheme(&s, &turned), true);
            for ((a, x), (b, y)) in small.gestures.iter().zip(&big.gestures) {
                assert_eq!(a, b);
                assert!((x - y).abs() < 1e-9, "{name} {a}: {x} vs {y}");
            }
            let (p, q) = (small.pose.unwrap(), big.pose.unwrap());
            assert!((q.scale / p.scale - 3.0).abs() < 1e-9);
            assert!((q.orientation[2] - 0.3).abs() < 1e-9, "{q:?}");
            // The origin turns with the face: it stays the same point of the face.
            let unturned = map.frame(&to_scheme(&s, &big68), true).pose.unwrap();
            let moved = rotate(&[unturned.position], [400.0, 300.0], 0.3)[0];
            assert!(
                (moved[0] - q.position[0]).abs() < 1e-9 && (moved[1] - q.position[1]).abs() < 1e-9
            );
        }
    }

    #[test]
    fn a_lost_frame_says_found_0_alone_and_a_scheme_without_eyes_sends_no_pose() {
        let s = Scheme::ibug68();
        let map = FaceOscMap::new(&s);
        let p = face68([200.0, 150.0], 80.0, 60.0, 10.0);
        let lost = map.frame(&p, false);
        assert!(
            !lost.found && lost.pose.is_none() && lost.gestures.is_empty() && lost.raw.is_empty()
        );
        // Points of another length (a bug upstream) are not measured.
        assert!(map.frame(&p[..10], true).raw.is_empty());
        let mut bare = s.clone();
        for pt in &mut bare.points {
            pt.ibug68 = None;
        }
        let map = FaceOscMap::new(&bare);
        let f = map.frame(&p, true);
        assert!(f.found && f.pose.is_none() && f.gestures.is_empty());
        assert_eq!(f.raw, p, "the scheme's own order");
        // Both eyes on one spot: no scale to divide by.
        let flat = vec![[5.0, 5.0]; 68];
        assert!(FaceOscMap::new(&s).frame(&flat, true).pose.is_none());
    }

    #[test]
    fn the_bundle_has_faceosc_s_addresses_and_types() {
        let s = Scheme::ibug68();
        let map = FaceOscMap::new(&s);
        let f = map.frame(&face68([200.0, 150.0], 80.0, 60.0, 10.0), true);
        let e = [0.5, -1.0, 2.0];
        let character = [1.0, 2.0, 3.0, 4.0];
        let extras = Extras {
            e: Some(&e),
            confidence: 0.75,
            character: Some(&character),
        };
        let bytes = encode(&bundle(&f, &extras)).unwrap();
        let (_, packet) = decode_udp(&bytes).unwrap();
        let OscPacket::Bundle(b) = packet else {
            panic!("not a bundle")
        };
        let got: Vec<(String, String)> = b
            .content
            .iter()
            .map(|p| match p {
                OscPacket::Message(m) => (
                    m.addr.clone(),
                    m.args
                        .iter()
                        .map(|a| match a {
                            OscType::Int(_) => 'i',
                            OscType::Float(_) => 'f',
                            _ => '?',
                        })
                        .collect(),
                ),
                OscPacket::Bundle(_) => panic!("nested bundle"),
            })
            .collect();
        let mut want: Vec<(String, String)> = vec![
            ("/found".into(), "i".into()),
            ("/pose/position".into(), "ff".into()),
            ("/pose/scale".into(), "f".into()),
            ("/pose/orientation".into(), "fff".into()),
        ];
        want.extend(GESTURES.iter().map(|g| (g.0.to_string(), "f".to_string())));
        want.push(("/raw".into(), "f".repeat(132)));
        want.push(("/mimic/e".into(), "fff".into()));
        want.push(("/mimic/confidence".into(), "f".into()));
        want.push(("/mimic/character".into(), "ffff".into()));
        assert_eq!(got, want);
        // Lost: /found 0, and mimic's confidence; no e, which only a tracked face has.
        let lost = encode(&bundle(&map.frame(&[], false), &extras)).unwrap();
        let OscPacket::Bundle(b) = decode_udp(&lost).unwrap().1 else {
            panic!("not a bundle")
        };
        let addrs: Vec<&str> = b
            .content
            .iter()
            .map(|p| match p {
                OscPacket::Message(m) => m.addr.as_str(),
                OscPacket::Bundle(_) => "",
            })
            .collect();
        assert_eq!(addrs, ["/found", "/mimic/confidence", "/mimic/character"]);
        let OscPacket::Message(found) = &b.content[0] else {
            panic!()
        };
        assert_eq!(found.args, [OscType::Int(0)]);
    }
}
