#!/usr/bin/env python3
"""Gates and speed of an int8 YOLO-pose model against its fp32 original, on held-out images.

Both models run in ONNX Runtime (CPU) on the same input: OpenCV decode, Ultralytics rect `LetterBox(auto=True)`
(long side 640, stride 32, pad 114; re-stated in quantize_int8.py), then the Ultralytics pose post-processing
(conf 0.25, greedy NMS IoU 0.7 as torchvision, boxes and keypoints mapped back to image pixels).

Reported per int8 model:
  matched   fp32 persons matched by an int8 person at IoU >= 0.5 (greedy: fp32 persons by score, each takes the
            free int8 person of highest IoU), as a % of fp32 persons; also the unmatched int8 persons
  OKS       mean COCO OKS (COCO-17 sigmas) of the matched pairs: scale = the fp32 box area, reference keypoints =
            the fp32 person's keypoints with visibility score > 0.5 (pairs with none are left out)
  crossings images whose best person score is >= 0.5 for one model and < 0.5 for the other
  speed     median ms per image (session.run only) of fp32 and int8 run alternately on the same images, after a
            warm-up, at intra_op_num_threads = 1 and 2 (--time N images; 0 skips timing)
With --eval-csv (the images.csv of one `omobot eval-falls --models FP32,INT8 ...` run) it also reports, per
viewpoint and classifier, the share of images with the same fall verdict and both accuracies.

Usage (from the repo root):
  python3 scripts/compare_int8.py --fp32 models/yolo11n-pose-dynamic.onnx --int8 models/yolo11n-pose-int8.onnx \
      --jsonl OUT/test_eval/poses.jsonl --dataset ../shared/data/falls/kaggle/fall_dataset --time 40 \
      [--eval-csv OUT/eval_int8/images.csv] [--json OUT/compare.json]
Needs: pip install onnxruntime opencv-python-headless numpy.
"""
import argparse
import csv
import json
import os
import statistics
import sys
import time

import numpy as np
import onnxruntime as ort

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from quantize_int8 import model_input  # noqa: E402  (the rect letterbox shared with the calibration)
from reference_detections import iou  # noqa: E402

# COCO-17 keypoint sigmas (pycocotools COCOeval.kpt_oks_sigmas)
SIGMAS = np.array([.26, .25, .25, .35, .35, .79, .79, .72, .72, .62, .62, 1.07, 1.07, .87, .87, .89, .89]) / 10.0


def session(path, threads):
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    return ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])


def postprocess(raw, gain, pad, size_wh, conf=0.25, iou_thres=0.7):
    """[56, A] model output -> persons (box xyxy, score, 17 x (x, y, visibility)) in image pixels."""
    out = raw.T
    out = out[out[:, 4] > conf]
    boxes = np.stack([out[:, 0] - out[:, 2] / 2, out[:, 1] - out[:, 3] / 2,
                      out[:, 0] + out[:, 2] / 2, out[:, 1] + out[:, 3] / 2], 1)
    order = np.argsort(-out[:, 4], kind="stable")
    keep = []
    while order.size:
        i = order[0]
        keep.append(i)
        order = order[1:][iou(boxes[i], boxes[order[1:]]) <= iou_thres]
    (w0, h0), (pad_x, pad_y) = size_wh, pad
    persons = []
    for i in keep[:300]:
        b = boxes[i].copy()
        b[[0, 2]] = ((b[[0, 2]] - pad_x) / gain).clip(0, w0)
        b[[1, 3]] = ((b[[1, 3]] - pad_y) / gain).clip(0, h0)
        k = out[i, 5:].reshape(17, 3).copy()
        k[:, 0] = ((k[:, 0] - pad_x) / gain).clip(0, w0)
        k[:, 1] = ((k[:, 1] - pad_y) / gain).clip(0, h0)
        persons.append({"box": b, "score": float(out[i, 4]), "kpts": k})
    return persons


def oks(ref, other):
    """COCO OKS of `other` against `ref` (fp32): scale = ref box area, reference = ref keypoints with vis > 0.5."""
    vis = ref["kpts"][:, 2] > 0.5
    if not vis.any():
        return None
    b = ref["box"]
    area = max((b[2] - b[0]) * (b[3] - b[1]), 1e-9)
    d2 = ((ref["kpts"][:, :2] - other["kpts"][:, :2]) ** 2).sum(1)
    e = d2 / ((2 * SIGMAS) ** 2) / area / 2
    return float(np.exp(-e[vis]).mean())


def match(ref_persons, persons, thres=0.5):
    """Greedy by fp32 score: list of (ref, int8) pairs with IoU >= thres, and the number of unmatched int8 persons."""
    free = list(range(len(persons)))
    pairs = []
    for r in sorted(ref_persons, key=lambda p: -p["score"]):
        if not free:
            break
        ious = iou(r["box"], np.array([persons[j]["box"] for j in free]))
        j = int(np.argmax(ious))
        if ious[j] >= thres:
            pairs.append((r, persons[free.pop(j)]))
    return pairs, len(free)


def list_images(args):
    paths = []
    if args.jsonl:
        with open(args.jsonl) as f:
            paths += [os.path.join(args.dataset, json.loads(line)["image"]) for line in f]
    paths += args.images or []
    if not paths:
        sys.exit("no images (--jsonl with --dataset, or --images)")
    return paths


def accuracy_gates(models, inputs, fp32_name):
    sessions = {n: session(p, 1) for n, p in models.items()}
    dets = {n: [] for n in models}
    for k, (x, gain, pad, wh) in enumerate(inputs):
        for n, s in sessions.items():
            raw = s.run(None, {s.get_inputs()[0].name: x})[0][0]
            dets[n].append(postprocess(raw, gain, pad, wh))
        if (k + 1) % 50 == 0:
            print(f"  detections {k + 1}/{len(inputs)}", flush=True)
    ref = dets[fp32_name]
    best = lambda ps: max((p["score"] for p in ps), default=0.0)  # noqa: E731
    results = {}
    for n in models:
        if n == fp32_name:
            continue
        n_ref = sum(len(r) for r in ref)
        n_matched, extra, oks_values, crossings, d_best = 0, 0, [], 0, []
        for r, q in zip(ref, dets[n]):
            pairs, unmatched = match(r, q)
            n_matched += len(pairs)
            extra += unmatched
            oks_values += [v for v in (oks(a, b) for a, b in pairs) if v is not None]
            crossings += (best(r) >= 0.5) != (best(q) >= 0.5)
            d_best.append(abs(best(r) - best(q)))
        results[n] = {"images": len(ref), "fp32_persons": n_ref, "int8_persons": sum(len(q) for q in dets[n]),
                      "matched": n_matched, "matched_pct": 100.0 * n_matched / max(n_ref, 1),
                      "unmatched_int8": extra, "mean_oks": float(np.mean(oks_values)) if oks_values else None,
                      "oks_pairs": len(oks_values), "best_score_crossings_0.5": int(crossings),
                      "mean_abs_best_score_diff": float(np.mean(d_best))}
    return results


def speed(models, inputs, threads, warmup=3):
    sessions = {n: session(p, threads) for n, p in models.items()}
    names = list(models)
    for x, *_ in inputs[:warmup]:
        for n in names:
            sessions[n].run(None, {sessions[n].get_inputs()[0].name: x})
    ms = {n: [] for n in names}
    for k, (x, *_) in enumerate(inputs):
        order = names[k % len(names):] + names[:k % len(names)]  # alternate who runs first
        for n in order:
            t = time.perf_counter()
            sessions[n].run(None, {sessions[n].get_inputs()[0].name: x})
            ms[n].append(1000 * (time.perf_counter() - t))
    return {n: statistics.median(v) for n, v in ms.items()}


def verdicts(csv_path, fp32_name, int8_names):
    """Per pov/classifier: same-verdict share and accuracies, from an eval-falls images.csv."""
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    out = {}
    for col in rows[0]:
        if not col.startswith(fp32_name + "/") or col.endswith(("/persons", "/best_score")):
            continue
        variant = col[len(fp32_name) + 1:]
        for n in int8_names:
            other = f"{n}/{variant}"
            if other not in rows[0]:
                continue
            same = sum(r[col] == r[other] for r in rows)
            acc = lambda c: sum(r[c] == r["truth"] for r in rows) / len(rows)  # noqa: E731
            out[f"{n}/{variant}"] = {"images": len(rows), "same_verdict_pct": 100.0 * same / len(rows),
                                     "accuracy_fp32": acc(col), "accuracy_int8": acc(other),
                                     "accuracy_diff_points": 100.0 * (acc(other) - acc(col))}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fp32", default="models/yolo11n-pose-dynamic.onnx")
    ap.add_argument("--int8", nargs="+", default=["models/yolo11n-pose-int8.onnx"])
    ap.add_argument("--jsonl", help="poses.jsonl of `omobot eval-falls --split test` (names the images)")
    ap.add_argument("--dataset", help="folder the jsonl image paths are relative to")
    ap.add_argument("--images", nargs="*")
    ap.add_argument("--square", action="store_true",
                    help="square 640x640 letterbox (LetterBox auto=False) instead of the rect one")
    ap.add_argument("--time", type=int, default=40, help="images timed per thread count (0 = no timing)")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--eval-csv", help="images.csv of `omobot eval-falls --models FP32,INT8...`")
    ap.add_argument("--no-gates", action="store_true", help="only timing / verdicts")
    ap.add_argument("--json", help="write the results here")
    args = ap.parse_args()

    stem = lambda p: os.path.splitext(os.path.basename(p))[0]  # noqa: E731
    models = {stem(args.fp32): args.fp32, **{stem(p): p for p in args.int8}}
    fp32_name = stem(args.fp32)
    need_images = not args.no_gates or args.time
    paths = list_images(args) if need_images else []
    print(f"{len(paths)} images; onnxruntime {ort.__version__}; load {os.getloadavg()[0]:.2f}", flush=True)
    inputs = [model_input(p, square=args.square) for p in paths]
    report = {"onnxruntime": ort.__version__, "images": len(paths), "models": models,
              "letterbox": "square" if args.square else "rect"}

    if not args.no_gates:
        report["gates"] = accuracy_gates(models, inputs, fp32_name)
        for n, g in report["gates"].items():
            print(f"{n}: matched {g['matched']}/{g['fp32_persons']} = {g['matched_pct']:.2f} %, "
                  f"mean OKS {g['mean_oks'] if g['mean_oks'] is None else round(g['mean_oks'], 4)} ({g['oks_pairs']} pairs), "
                  f"best-score 0.5 crossings {g['best_score_crossings_0.5']}/{g['images']}, "
                  f"unmatched int8 {g['unmatched_int8']}, mean |d best score| {g['mean_abs_best_score_diff']:.4f}")
    if args.eval_csv:
        report["verdicts"] = verdicts(args.eval_csv, fp32_name, [stem(p) for p in args.int8])
        for v, g in report["verdicts"].items():
            print(f"{v}: same verdict {g['same_verdict_pct']:.2f} % of {g['images']}, accuracy fp32 "
                  f"{g['accuracy_fp32']:.4f} int8 {g['accuracy_int8']:.4f} ({g['accuracy_diff_points']:+.2f} points)")
    if args.time:
        report["load_before_timing"] = os.getloadavg()
        report["speed_ms"] = {}
        timed = inputs[:: max(1, len(inputs) // args.time)][: args.time]
        for t in [int(v) for v in args.threads.split(",")]:
            med = speed(models, timed, t)
            report["speed_ms"][t] = med
            print(f"threads {t} ({len(timed)} images, load {os.getloadavg()[0]:.2f}): " + ", ".join(
                f"{n} {m:.1f} ms" + ("" if n == fp32_name else f" ({m / med[fp32_name]:.2f}x fp32)")
                for n, m in med.items()), flush=True)
    gates = []  # the gates: matched >= 97 %, mean OKS >= 0.9, same verdict >= 98 %, accuracy within 1 point
    for n, g in report.get("gates", {}).items():
        gates += [(f"{n} matched >= 97 %", g["matched_pct"] >= 97.0),
                  (f"{n} mean OKS >= 0.9", (g["mean_oks"] or 0.0) >= 0.9)]
    for v, g in report.get("verdicts", {}).items():
        gates += [(f"{v} same verdict >= 98 %", g["same_verdict_pct"] >= 98.0),
                  (f"{v} accuracy within 1 point", abs(g["accuracy_diff_points"]) <= 1.0 + 1e-9)]
    if gates:
        report["gate_results"] = {k: ok for k, ok in gates}
        failed = [k for k, ok in gates if not ok]
        print(f"gates: {len(gates) - len(failed)}/{len(gates)} pass" + ("" if not failed else "; FAIL: " + ", ".join(failed)))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
