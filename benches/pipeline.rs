//! Criterion benchmarks of the CPU stages around the model: letterbox, fused warp + letterbox,
//! decode + NMS. The whole pipeline against bare inference (which needs a runtime) is measured
//! by `omobot bench`, which prints the ratios.

use criterion::{Criterion, criterion_group, criterion_main};
use omobot::core::{PinholeCamera, ViewpointConfig, viewpoint_homography};
use omobot::vision::{DecodeParams, LetterboxGeometry, decode_predictions, fill_input, load_rgb};
use std::hint::black_box;

fn stages(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let Ok(img) = load_rgb(&root.join("assets/images/zidane.jpg")) else { return };
    let geom = LetterboxGeometry::new(img.width(), img.height(), 640, 640);
    let mut buf = vec![0.0f32; 3 * 640 * 640];
    c.bench_function("letterbox 1280x720 -> 640", |b| b.iter(|| fill_input(black_box(&img), None, &geom, &mut buf)));
    let cam = PinholeCamera::from_hfov(omobot::core::OMOBOT_CAMERA_HFOV_RAD, img.width(), img.height()).unwrap_or_else(|_| unreachable!());
    if let Ok(view) = viewpoint_homography(&cam, &cam, &ViewpointConfig::default(), 2.5) {
        c.bench_function("warp+letterbox 1280x720 -> 640", |b| {
            b.iter(|| fill_input(black_box(&img), Some(&view.homography), &geom, &mut buf))
        });
    }
    // A synthetic head with a few hundred candidates above threshold, like a crowded frame.
    let mut head = ndarray::Array2::<f32>::zeros((56, 8400));
    for a in 0..8400 {
        head[(0, a)] = (a % 80) as f32 * 8.0;
        head[(1, a)] = (a / 80) as f32 * 6.0;
        head[(2, a)] = 40.0;
        head[(3, a)] = 90.0;
        head[(4, a)] = if a % 20 == 0 { 0.3 + (a % 7) as f32 * 0.1 } else { 0.01 };
    }
    c.bench_function("decode+nms 8400 anchors", |b| b.iter(|| decode_predictions(black_box(head.view()), &DecodeParams::default())));
}

criterion_group!(benches, stages);
criterion_main!(benches);
