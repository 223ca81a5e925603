//! Geometric augmentation of a detected person's keypoints for training the fall classifier:
//! an in-plane rotation (a camera's roll) and a re-view from another camera (its height, distance,
//! pitch and the person's heading on the floor).
//!
//! # Re-view
//! The photo's camera is taken to be a pinhole of horizontal field of view `hfov_rad` at the image
//! centre, between 0.8 and 1.6 m above the floor. The person's keypoints are lifted to 3-D on a
//! plane: a fallen person lies on the floor (each keypoint's ray meets the floor; the camera's
//! pitch puts the box centre at the distance its size gives a 1.6 m body), an upright person stands
//! on a vertical plane facing the camera (at that distance, its feet at the box's bottom on the
//! floor). The body then turns about the vertical through the box centre (any heading when
//! fallen, within ±0.8 rad when upright) and is seen by a new camera 0.6–2.2 m above the floor and
//! 0.8–3 m away in any direction, aimed at the body with a little jitter and roll. A body lying
//! along the line of sight of a camera looking down is what this adds: it looks upright in the
//! image, as people fallen on the floor do in hand-held photos taken from above, and as the
//! training photos (mostly side views of people lying across the frame) never show it.
//!
//! Planes are a coarse model (people curl, sit, kneel); the keypoints' scores are kept and the box
//! is the new keypoints' extent with the old box's margins around the old keypoints.

use std::f64::consts::PI;

use nalgebra::Matrix3;
use omobot_core::{BoxXyxy, Homography, Person};
use omobot_vision::person_in_view;
use rand::Rng;
use rand_distr::StandardNormal;

/// Keypoints scored at least this much are moved and bound the box; the rest move too (their
/// scores stay below the classifiers' thresholds).
const SEEN_SCORE: f32 = 0.05;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn unit(a: V3) -> Option<V3> {
    let n = dot(a, a).sqrt();
    (n > 1e-9 && n.is_finite()).then(|| [a[0] / n, a[1] / n, a[2] / n])
}

fn normal(rng: &mut impl Rng, sigma: f64) -> f64 {
    sigma * rng.sample::<f64, _>(StandardNormal)
}

/// The person turned by `angle_rad` about its box centre (image y down, so a positive angle turns
/// clockwise on screen): [`person_in_view`] of the turn, so the box becomes the turned box's
/// enclosing box. A person whose box centre is not finite is kept as it is.
pub(crate) fn rotated(person: &Person, angle_rad: f64) -> Person {
    let b = person.bbox;
    let (cx, cy) = (0.5 * f64::from(b.x1 + b.x2), 0.5 * f64::from(b.y1 + b.y2));
    let (s, c) = angle_rad.sin_cos();
    // x' = c·(x − cx) − s·(y − cy) + cx, y' = s·(x − cx) + c·(y − cy) + cy.
    let turn = Matrix3::new(c, -s, cx - c * cx + s * cy, s, c, cy - s * cx - c * cy, 0.0, 0.0, 1.0);
    match Homography::new(turn) {
        Some(turn) => person_in_view(person, &turn),
        None => person.clone(),
    }
}

/// The person re-viewed from a random camera (see the module docs), in an image of
/// `image_size_px` (width, height) taken with a horizontal field of view of `hfov_rad`; `None`
/// when the new camera would see a keypoint behind it, fewer than two keypoints are seen, or the
/// geometry degenerates.
pub(crate) fn reviewed(person: &Person, image_size_px: (u32, u32), fallen: bool, hfov_rad: f64, rng: &mut impl Rng) -> Option<Person> {
    let (w, h) = (f64::from(image_size_px.0), f64::from(image_size_px.1));
    let f = 0.5 * w / (0.5 * hfov_rad).tan();
    if !(f.is_finite() && f > 0.0 && h > 0.0) {
        return None;
    }
    let (cx, cy) = (0.5 * w, 0.5 * h);
    let b = person.bbox;
    let (bw, bh) = (f64::from(b.width()), f64::from(b.height()));
    let anchor = (0.5 * f64::from(b.x1 + b.x2), 0.5 * f64::from(b.y1 + b.y2));
    let kps: Vec<(f64, f64)> = person.keypoints.iter().map(|k| (f64::from(k.x), f64::from(k.y))).collect();
    if kps.iter().any(|(x, y)| !(x.is_finite() && y.is_finite()))
        || !(anchor.0.is_finite() && anchor.1.is_finite() && bw.is_finite() && bh.is_finite())
    {
        return None;
    }
    let seen: Vec<bool> = person.keypoints.iter().map(|k| k.score >= SEEN_SCORE).collect();
    // The photo's camera at (0, −h0, 0) (world y down, the floor at y = 0), pitched down by th0.
    let h0: f64 = rng.random_range(0.8..1.6);
    let (z, th0) = if fallen {
        let z = (f * 1.6 / bw.max(bh).max(1.0)).clamp(0.8, 10.0);
        (z, h0.atan2(z) - ((anchor.1 - cy) / f).atan())
    } else {
        ((f * 1.6 / bh.max(1.0)).clamp(0.8, 10.0), rng.random_range(0.0..0.3))
    };
    let (s0, c0) = th0.sin_cos();
    let ray = |u: f64, v: f64| -> V3 {
        let d = [(u - cx) / f, (v - cy) / f, 1.0];
        [d[0], d[1] * c0 + d[2] * s0, -d[1] * s0 + d[2] * c0]
    };
    let cam0 = [0.0, -h0, 0.0];
    let along = |d: V3, t: f64| [cam0[0] + d[0] * t, cam0[1] + d[1] * t, cam0[2] + d[2] * t];
    let da = ray(anchor.0, anchor.1);
    let (points, a): (Vec<V3>, V3) = if fallen {
        let on_floor = |d: V3| {
            let mut p = along(d, h0 / d[1].max(0.03));
            p[1] = 0.0;
            p
        };
        let a = on_floor(da);
        let pts = kps.iter().map(|&(u, v)| on_floor(ray(u, v))).map(|p| [0, 1, 2].map(|i| p[i].clamp(a[i] - 3.0, a[i] + 3.0))).collect();
        (pts, a)
    } else {
        if da[2] <= 1e-3 {
            return None;
        }
        let a = along(da, z / da[2]);
        let db = ray(anchor.0, f64::from(b.y2));
        if db[2] <= 1e-3 {
            return None;
        }
        let foot_y = along(db, a[2] / db[2])[1];
        let pts = kps
            .iter()
            .map(|&(u, v)| {
                let d = ray(u, v);
                let mut p = along(d, a[2] / d[2].max(1e-3));
                p[1] -= foot_y;
                p
            })
            .collect();
        (pts, [a[0], a[1] - foot_y, a[2]])
    };
    // Turn the body about the vertical through the anchor.
    let psi = if fallen { rng.random_range(-PI..PI) } else { rng.random_range(-0.8..0.8) };
    let (s, c) = f64::sin_cos(psi);
    let q: Vec<V3> = points
        .iter()
        .map(|p| {
            let d = sub(*p, a);
            [c * d[0] + s * d[2], d[1], -s * d[0] + c * d[2]]
        })
        .collect();
    // The new camera, aimed at the body.
    let h1: f64 = rng.random_range(0.6..2.2);
    let dist: f64 = rng.random_range(0.8..3.0);
    let az: f64 = rng.random_range(-PI..PI);
    let cam = [dist * az.sin(), -h1, dist * az.cos()];
    let seen_y: Vec<f64> = q.iter().zip(&seen).filter(|(_, s)| **s).map(|(p, _)| p[1]).collect();
    let mid_y = if fallen || seen_y.is_empty() { 0.0 } else { seen_y.iter().sum::<f64>() / seen_y.len() as f64 };
    let target = [normal(rng, 0.15), mid_y + normal(rng, 0.15), normal(rng, 0.15)];
    let forward = unit(sub(target, cam))?;
    let right = unit(cross(forward, [0.0, -1.0, 0.0]))?;
    let down = cross(forward, right);
    let (sr, cr) = normal(rng, 0.1).sin_cos();
    let (right, down) = ([0, 1, 2].map(|i| cr * right[i] - sr * down[i]), [0, 1, 2].map(|i| sr * right[i] + cr * down[i]));
    let mut out = person.clone();
    let mut moved = Vec::new();
    for ((k, p), s) in out.keypoints.iter_mut().zip(&q).zip(&seen) {
        let d = sub(*p, cam);
        let depth = dot(d, forward);
        if *s && depth < 0.2 {
            return None;
        }
        let depth = depth.max(0.2);
        let (u, v) = (f * dot(d, right) / depth + cx, f * dot(d, down) / depth + cy);
        if !(u.is_finite() && v.is_finite()) {
            return None;
        }
        (k.x, k.y) = (u as f32, v as f32);
        if *s {
            moved.push((u, v));
        }
    }
    if moved.len() < 2 {
        return None;
    }
    let extent = |pts: &mut dyn Iterator<Item = (f64, f64)>| {
        pts.fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |e, (x, y)| {
            [e[0].min(x), e[1].min(y), e[2].max(x), e[3].max(y)]
        })
    };
    let old = extent(&mut kps.iter().zip(&seen).filter(|(_, s)| **s).map(|(p, _)| *p));
    let new = extent(&mut moved.iter().copied());
    let (ow, oh) = ((old[2] - old[0]).max(1.0), (old[3] - old[1]).max(1.0));
    let (nw, nh) = ((new[2] - new[0]).max(1.0), (new[3] - new[1]).max(1.0));
    let margin = |m: f64| m.clamp(0.0, 0.5);
    let (ml, mr) = (margin((old[0] - f64::from(b.x1)) / ow), margin((f64::from(b.x2) - old[2]) / ow));
    let (mt, mb) = (margin((old[1] - f64::from(b.y1)) / oh), margin((f64::from(b.y2) - old[3]) / oh));
    out.bbox = BoxXyxy {
        x1: (new[0] - ml * nw) as f32,
        y1: (new[1] - mt * nh) as f32,
        x2: (new[2] + mr * nw) as f32,
        y2: (new[3] + mb * nh) as f32,
    };
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use omobot_core::Keypoint;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Shoulders, hips, knees and ankles at the given (x, y) pairs, both sides alike.
    fn body(points: [(f32, f32); 4], bbox: BoxXyxy) -> Person {
        let mut kp = [Keypoint::default(); 17];
        for (j, &(x, y)) in points.iter().enumerate() {
            for i in [5 + 6 * j.min(1) + 2 * j.saturating_sub(1), 6 + 6 * j.min(1) + 2 * j.saturating_sub(1)] {
                kp[i] = Keypoint { x, y, score: 0.9 };
            }
        }
        Person { bbox, score: 0.9, keypoints: kp }
    }

    fn vertical_share(p: &Person) -> f32 {
        // |dy| over the length of shoulder → ankle.
        let (s, a) = (p.keypoints[5], p.keypoints[15]);
        (a.y - s.y).abs() / (a.x - s.x).hypot(a.y - s.y).max(1e-6)
    }

    #[test]
    fn rotation_keeps_lengths_and_a_full_turn_is_the_identity() {
        let p = body([(50.0, 100.0), (50.0, 200.0), (60.0, 300.0), (50.0, 400.0)], BoxXyxy { x1: 20.0, y1: 80.0, x2: 90.0, y2: 410.0 });
        let r = rotated(&p, 0.7);
        let len = |q: &Person| (q.keypoints[5].x - q.keypoints[15].x).hypot(q.keypoints[5].y - q.keypoints[15].y);
        assert!((len(&r) - len(&p)).abs() < 1e-3);
        // A quarter turn stands the 70 × 330 box on its side about its centre (55, 245).
        let q = rotated(&p, 0.5 * PI);
        for (got, want) in [(q.bbox.x1, -110.0), (q.bbox.y1, 210.0), (q.bbox.x2, 220.0), (q.bbox.y2, 280.0)] {
            assert!((got - want).abs() < 1e-3, "{:?}", q.bbox);
        }
        let back = rotated(&rotated(&p, 2.0), 2.0 * PI - 2.0);
        for (a, b) in back.keypoints.iter().zip(&p.keypoints) {
            assert!((a.x - b.x).abs() < 1e-3 && (a.y - b.y).abs() < 1e-3);
        }
    }

    #[test]
    fn a_lying_person_seen_from_above_can_look_upright_and_a_standing_one_stays_upright() {
        // 640×480 photo: a person lying across the frame near the bottom, one standing.
        let lying =
            body([(200.0, 400.0), (300.0, 405.0), (380.0, 402.0), (460.0, 400.0)], BoxXyxy { x1: 180.0, y1: 380.0, x2: 480.0, y2: 425.0 });
        let standing =
            body([(320.0, 150.0), (320.0, 250.0), (322.0, 330.0), (320.0, 410.0)], BoxXyxy { x1: 290.0, y1: 110.0, x2: 350.0, y2: 420.0 });
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut lying_upright, mut standing_upright, mut views) = (0, 0, 0);
        for _ in 0..200 {
            let (Some(l), Some(s)) =
                (reviewed(&lying, (640, 480), true, 1.0352, &mut rng), reviewed(&standing, (640, 480), false, 1.0352, &mut rng))
            else {
                continue;
            };
            views += 1;
            lying_upright += usize::from(vertical_share(&l) > 0.8);
            standing_upright += usize::from(vertical_share(&s) > 0.8);
            assert!(l.bbox.x1 <= l.keypoints[5].x && l.keypoints[5].x <= l.bbox.x2, "the box holds the keypoints");
        }
        assert!(views > 150, "{views} of 200 re-views succeeded");
        assert!(lying_upright > views / 10, "a lying body along the line of sight looks upright: {lying_upright} of {views}");
        assert!(standing_upright > views * 9 / 10, "standing stays upright: {standing_upright} of {views}");
    }

    #[test]
    fn odd_persons_do_not_panic() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut p = body([(f32::NAN, 1.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0)], BoxXyxy { x1: 0.0, y1: 0.0, x2: 0.0, y2: 0.0 });
        assert!(reviewed(&p, (640, 480), true, 1.0, &mut rng).is_none());
        p.keypoints[5].x = 0.0;
        let _ = reviewed(&p, (640, 480), false, 1.0, &mut rng);
        let _ = reviewed(&p, (0, 0), true, 1.0, &mut rng);
    }
}
