//! The paper's human-viewpoint search on a real photo: batched views equal views run one by one,
//! detections come back in the input image's pixels, and the reduced-size ranking finds the person.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use omobot::core::{PinholeCamera, ViewpointConfig, sample_views};
use omobot::vision::{BackendChoice, DetectConfig, PoseEstimator, ViewCriterion, ViewScorer, ViewSearch, load_rgb};

fn estimator() -> Option<PoseEstimator> {
    let backend = if omobot::vision::find_onnxruntime().is_ok() {
        BackendChoice::OnnxRuntime
    } else if cfg!(feature = "tract") {
        BackendChoice::Tract
    } else {
        common::require(false, "an inference backend (ONNX Runtime or the tract feature)");
        return None;
    };
    Some(PoseEstimator::load(&common::root().join("models/yolo11n-pose-dynamic.onnx"), backend, DetectConfig::default()).unwrap())
}

#[test]
fn batched_views_equal_single_views_and_map_back_to_the_source() {
    let Some(mut est) = estimator() else { return };
    let img = load_rgb(&common::root().join("assets/images/bus.jpg")).unwrap();
    let cam = PinholeCamera::from_hfov(omobot::core::OMOBOT_CAMERA_HFOV_RAD, img.width(), img.height()).unwrap();
    let views = sample_views(&cam, &cam, &ViewpointConfig::default(), 2.0, 6.0, 5).unwrap();
    let all = est.detect_views(&img, &views, ViewSearch::Exhaustive).unwrap();
    assert_eq!(all.view_scores.len(), 5);
    for (i, v) in views.iter().enumerate() {
        let single = est.detect_views(&img, std::slice::from_ref(v), ViewSearch::Exhaustive).unwrap();
        assert!((single.view_scores[0] - all.view_scores[i]).abs() < 1e-3, "view {i}: {} vs {}", single.view_scores[0], all.view_scores[i]);
    }
    let chosen = all.chosen.unwrap();
    let best = all.view_scores.iter().cloned().fold(0.0, f32::max);
    assert_eq!(all.view_scores[chosen.index], best);
    // Mapped back with H⁻¹, the warped view's persons overlap the robot view's persons.
    let robot = est.detect(&img).unwrap();
    for p in all.persons.iter().filter(|p| p.score > 0.7) {
        let best_iou = robot.iter().map(|r| r.bbox.iou(&p.bbox)).fold(0.0, f32::max);
        assert!(best_iou > 0.5, "person {:?} has no match in the robot view (IoU {best_iou})", p.bbox);
        assert!(p.bbox.x2 <= img.width() as f32 && p.bbox.y2 <= img.height() as f32);
    }
}

#[test]
fn ranked_search_runs_one_full_size_view() {
    let Some(mut est) = estimator() else { return };
    let img = load_rgb(&common::root().join("assets/images/zidane.jpg")).unwrap();
    let cam = PinholeCamera::from_hfov(omobot::core::OMOBOT_CAMERA_HFOV_RAD, img.width(), img.height()).unwrap();
    let views = sample_views(&cam, &cam, &ViewpointConfig::default(), 1.5, 4.0, 5).unwrap();
    let ranked = est.detect_views(&img, &views, ViewSearch::Ranked { rank_input_size: 320 }).unwrap();
    let chosen = ranked.chosen.unwrap();
    assert!(!ranked.persons.is_empty());
    assert!(chosen.best_score > 0.5);
    assert!(est.detect_views(&img, &views, ViewSearch::Ranked { rank_input_size: 100 }).is_err());
}

#[test]
fn a_ranking_model_only_picks_the_view_the_main_model_then_runs() {
    if omobot::vision::find_onnxruntime().is_err() {
        common::require(false, "ONNX Runtime (the int8 ranking model)");
        return;
    }
    let Some(est) = estimator() else { return };
    let backend = BackendChoice::OnnxRuntime;
    let int8 = omobot::vision::load_model(&common::root().join("models/yolo11n-pose-int8.onnx"), backend, &Default::default()).unwrap();
    let mut est = est.with_rank_model(int8).unwrap();
    assert!(est.has_rank_model());
    let img = load_rgb(&common::root().join("assets/images/bus.jpg")).unwrap();
    let cam = PinholeCamera::from_hfov(omobot::core::OMOBOT_CAMERA_HFOV_RAD, img.width(), img.height()).unwrap();
    let views = sample_views(&cam, &cam, &ViewpointConfig::default(), 1.0, 4.0, 5).unwrap();
    let ranked = est.detect_views(&img, &views, ViewSearch::Ranked { rank_input_size: 320 }).unwrap();
    let chosen = ranked.chosen.unwrap();
    // The persons returned are the main (fp32) model's at full size in the chosen view.
    let full = est.detect_each_view(&img, &views, est.config().input_size).unwrap();
    assert_eq!(ranked.persons, full[chosen.index]);
    assert!(!ranked.persons.is_empty());
    // The static export has a fixed input: it cannot rank views at another size.
    let Some(main) = estimator() else { return };
    let fixed = omobot::vision::load_model(&common::root().join("models/yolo11n-pose.onnx"), backend, &Default::default()).unwrap();
    let e = main.with_rank_model(fixed).err().expect("a fixed-size ranking model is refused").to_string();
    assert!(e.contains("dynamic"), "{e}");
}

#[test]
fn every_criterion_ranks_the_views_each_view_run_finds() {
    let Some(mut est) = estimator() else { return };
    let img = load_rgb(&common::root().join("assets/images/bus.jpg")).unwrap();
    let cam = PinholeCamera::from_hfov(omobot::core::OMOBOT_CAMERA_HFOV_RAD, img.width(), img.height()).unwrap();
    let views = sample_views(&cam, &cam, &ViewpointConfig::default(), 1.0, 4.0, 5).unwrap();
    let per_view = est.detect_each_view(&img, &views, 640).unwrap();
    assert_eq!(per_view.len(), 5);
    let scorer = ViewScorer::load_default(None).unwrap();
    assert!(ViewCriterion::Learned.rank(&per_view, &views, None).is_err(), "the learned criterion needs its scorer");
    for criterion in [ViewCriterion::BestScore, ViewCriterion::Keypoints, ViewCriterion::Agreement, ViewCriterion::Learned] {
        let ranks = criterion.rank(&per_view, &views, Some(&scorer)).unwrap();
        let found = est.detect_views_by(&img, &views, ViewSearch::Exhaustive, criterion, Some(&scorer)).unwrap();
        // The exhaustive search ranks exactly what running each view gives, and keeps the top view.
        for (a, b) in ranks.iter().zip(&found.view_scores) {
            assert!((a - b).abs() < 1e-3, "{}: {ranks:?} vs {:?}", criterion.name(), found.view_scores);
        }
        let chosen = found.chosen.unwrap();
        assert_eq!(ranks[chosen.index], ranks.iter().cloned().fold(0.0, f32::max), "{}", criterion.name());
        assert!(ranks.iter().all(|r| (0.0..=1.0).contains(r)), "{}: {ranks:?}", criterion.name());
    }
    assert!(est.detect_each_view(&img, &views, 100).is_err(), "a size that is no multiple of 32");
}

#[test]
fn committed_photos_are_the_shared_ones() {
    let Some(data) = common::data_dir() else {
        common::require(false, "the shared data folder (OMOBOT_DATA or ../shared/data)");
        return;
    };
    for name in ["bus.jpg", "zidane.jpg"] {
        let a = std::fs::read(common::root().join("assets/images").join(name)).unwrap();
        let b = std::fs::read(data.join("images").join(name)).unwrap();
        assert_eq!(a, b, "{name} differs from the shared copy");
    }
}
