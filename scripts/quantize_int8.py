#!/usr/bin/env python3
"""Static int8 (QDQ) quantization of the YOLO11n-pose ONNX export, with the detection head's decode kept in float.

Why the cut: the pose head ends in one Concat that joins boxes (cx, cy, w, h in input pixels, 0..640), person
scores (0..1) and keypoints (x, y in pixels, visibility 0..1) into `output0` [N, 56, A]. Quantizing the whole
graph gives that tensor one uint8 scale of about 640/255 = 2.5, so every score and visibility rounds to 0.
Here the decode (per-level Reshape/Concat, DFL softmax + conv, anchor/stride box decode, score Sigmoid, keypoint
decode, final Concat) stays float, and `--cut` chooses how much of the head before it stays float too:

  decode    only the decode above (the head's convolutions are int8)
  head-out  + the three 1x1 output convs of every level (cv2.i.2 box DFL logits, cv3.i.2 class logit,
            cv4.i.2 keypoint logits), so the raw head outputs are float and not requantized
  head-cls  + the whole person-score branch cv3 (depthwise + 1x1 convs: cheap, and the score decides NMS,
            the 0.5 rotation fallback and which person is judged)
  head-kpt  + the whole keypoint branch cv4 (keypoints are the most precision-hungry output)
  head      the whole head (model.23 in YOLO11) in float; only the backbone and neck are int8

Defaults (what made models/yolo11n-pose-int8.onnx): `--cut head-cls`, backbone blocks 0-2 float
(`--float-blocks 0,1,2`: per-block tests showed they add the most int8 error, and with 3-64 channels they gain
almost nothing from int8), uint8 activations / int8 per-channel symmetric weights (u8s8, the VNNI/AMX kernels),
Percentile 99.999 calibration (asymmetric ranges; plain MinMax ranges are set by rare outliers and lose 1-2 % of
the persons), then a bias correction for the int8 weights (see `correct_biases`).

Calibration input is exactly the model's real input: OpenCV decode (BGR -> RGB), Ultralytics `LetterBox(auto=True)`
(rect: the longer side scaled to 640, each side padded to a multiple of 32 with 114, cv2.resize INTER_LINEAR +
copyMakeBorder, centred), float32 0..1, NCHW, batch 1. Use only training-group images (the project splits the Kaggle
set by `source_group`; get the list from `omobot eval-falls ... --split train`'s poses.jsonl).

Usage (from the repo root; the defaults reproduce the committed model byte for byte):
  omobot eval-falls ../shared/data/falls/kaggle --split train --pov robot --classifier rules --jobs 1 --out OUT/train_eval
  python3 scripts/quantize_int8.py --calib-jsonl OUT/train_eval/poses.jsonl \
      --dataset ../shared/data/falls/kaggle/fall_dataset --out models/yolo11n-pose-int8.onnx
  (--calib-images FILE_OR_DIR... instead of --calib-jsonl; --cache FILE reuses calibration ranges between runs)

Writes the model, prints its sha256, and writes a JSON record of how it was made (`--record`, default: the output
path with .json). Needs: pip install onnxruntime onnx opencv-python-headless numpy. Nothing is downloaded.
"""
import argparse
import datetime
import hashlib
import json
import os
import sys
import tempfile
import time

import cv2
import numpy as np
import onnx
import onnxruntime as ort
from onnxruntime.quantization import (CalibrationDataReader, CalibrationMethod, QuantFormat, QuantType,
                                      quantize_static)
from onnxruntime.quantization.shape_inference import quant_pre_process

IMAGE_EXTS = (".jpg", ".jpeg", ".png", ".bmp", ".webp")
CUTS = ("none", "decode", "head-out", "head-cls", "head-kpt", "head")


def letterbox_rect(img, size=640, stride=32, pad=114, square=False):
    """Ultralytics LetterBox(new_shape=size, auto=True, center=True): returns (image, gain, (left, top)).

    square=True is LetterBox(auto=False): padded to size x size (what the static 640x640 export needs)."""
    h0, w0 = img.shape[:2]
    r = min(size / h0, size / w0)
    new_unpad = max(round(w0 * r), 1), max(round(h0 * r), 1)
    dw, dh = size - new_unpad[0], size - new_unpad[1]
    if not square:
        dw, dh = np.mod(dw, stride), np.mod(dh, stride)
    dw, dh = dw / 2, dh / 2
    if (w0, h0) != new_unpad:
        img = cv2.resize(img, new_unpad, interpolation=cv2.INTER_LINEAR)
    top, bottom = round(dh - 0.1), round(dh + 0.1)
    left, right = round(dw - 0.1), round(dw + 0.1)
    img = cv2.copyMakeBorder(img, top, bottom, left, right, cv2.BORDER_CONSTANT, value=(pad, pad, pad))
    return img, r, (left, top)


def model_input(path, size=640, square=False):
    """Image file -> (NCHW float32 RGB 0..1 tensor, gain, (pad_x, pad_y), (w0, h0))."""
    bgr = cv2.imread(path, cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"cannot read image {path}")
    lb, gain, pad = letterbox_rect(bgr, size, square=square)
    x = np.ascontiguousarray(lb[..., ::-1].transpose(2, 0, 1), dtype=np.float32)[None] / 255.0
    return x, gain, pad, (bgr.shape[1], bgr.shape[0])


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def list_images(args):
    """Calibration images in a fixed order, then `--count` of them taken evenly spaced (deterministic)."""
    paths = []
    if args.calib_jsonl:
        if not args.dataset:
            sys.exit("--calib-jsonl needs --dataset (the folder its image paths are relative to)")
        with open(args.calib_jsonl) as f:
            for line in f:
                rec = json.loads(line)
                paths.append(os.path.join(args.dataset, rec["image"]))
    for p in args.calib_images or []:
        if os.path.isdir(p):
            for root, _, files in os.walk(p):
                paths += [os.path.join(root, n) for n in files if n.lower().endswith(IMAGE_EXTS)]
        elif p.lower().endswith(IMAGE_EXTS):
            paths.append(p)
        else:  # a text list, one path a line
            with open(p) as f:
                paths += [line.strip() for line in f if line.strip()]
    paths = sorted(dict.fromkeys(paths))
    if not paths:
        sys.exit("no calibration images")
    if args.count and args.count < len(paths):
        idx = np.unique(np.linspace(0, len(paths) - 1, args.count).round().astype(int))
        paths = [paths[i] for i in idx]
    return paths


class LetterboxReader(CalibrationDataReader):
    """Feeds one letterboxed image at a time (each keeps its own rect shape; the model is dynamic)."""

    def __init__(self, paths, input_name, size):
        self.paths, self.input_name, self.size = paths, input_name, size
        self.i, self.end = 0, len(paths)
        self.t0 = time.time()

    def get_next(self):
        if self.i >= self.end:
            return None
        x = model_input(self.paths[self.i], self.size)[0]
        self.i += 1
        if self.i % 25 == 0 or self.i == len(self.paths):
            print(f"  calibration {self.i}/{len(self.paths)} ({time.time() - self.t0:.0f} s)", flush=True)
        return {self.input_name: x}

    def __len__(self):
        return len(self.paths)

    def rewind(self):
        self.i = 0

    def set_range(self, start_index, end_index):
        """Used by CalibStridedMinMax: histogram calibrators then hold only one stride of activations at a time."""
        self.i, self.end = start_index, min(end_index, len(self.paths))


def head_prefix(model):
    """Name prefix of the pose head, the block holding the DFL: /model.23/ in YOLO11, /model.22/ in YOLOv8."""
    for n in model.graph.node:
        if "/dfl/" in n.name:
            return n.name.split("/dfl/")[0] + "/"
    sys.exit("no DFL node in the graph: not an Ultralytics detection/pose export")


def excluded_nodes(model, cut):
    """Node names kept in float for a cut (see the module doc)."""
    names = [n.name for n in model.graph.node]
    if cut == "none":
        return []
    hp = head_prefix(model)
    head = [n for n in names if n.startswith(hp)]
    decode = [n for n in head if not n.startswith(hp + "cv")]  # dfl/*, Reshape/Concat/Sigmoid/Slice/Mul/Add/Sub/Div
    if cut == "decode":
        return decode
    out_convs = [n for n in head for b in ("cv2", "cv3", "cv4") for i in range(3)
                 if n.startswith(f"{hp}{b}.{i}/{b}.{i}.2/")]
    if cut == "head-out":
        return decode + out_convs
    if cut in ("head-kpt", "head-cls"):
        branch = hp + ("cv4." if cut == "head-kpt" else "cv3.")
        return decode + [n for n in head if n in set(out_convs) or n.startswith(branch)]
    if cut == "head":
        return head
    raise ValueError(cut)


def conv_input_means(model, paths, input_name, size):
    """Per-channel mean of every Conv input of the float model over `paths` (spatial and image mean)."""
    from onnx import TensorProto, helper

    taps = sorted({n.input[0] for n in model.graph.node if n.op_type == "Conv"} - {input_name})
    tapped = onnx.ModelProto()
    tapped.CopyFrom(model)
    del tapped.graph.output[:]
    for t in taps:
        tapped.graph.output.append(helper.make_tensor_value_info(t, TensorProto.FLOAT, None))
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    sess = ort.InferenceSession(tapped.SerializeToString(), so, providers=["CPUExecutionProvider"])
    sums = {}
    for p in paths:
        x = model_input(p, size)[0]
        values = dict(zip(taps, sess.run(taps, {input_name: x})))
        values[input_name] = x
        for t, v in values.items():
            sums[t] = sums.get(t, 0.0) + v.astype(np.float64).mean(axis=(0, 2, 3))
    return {t: v / len(paths) for t, v in sums.items()}


def correct_biases(qdq_path, float_model, means):
    """Bias correction for the int8 weights (Nagel et al. 2019, "Data-Free Quantization", sec. 4.2).

    Rounding a conv's weights to int8 shifts its output by E[(Q(W) - W) x] = (Q(W) - W) mu, mu the mean of its
    input channels, and the shift adds up through the network. For every quantized Conv of the QDQ model this reads
    the int8 weights and scales ORT wrote, computes the shift against the float weights and subtracts it from the
    int32 bias (bias scale = input scale x weight scale). Returns (convs corrected, mean |shift| / mean |bias|)."""
    from onnx import numpy_helper

    q = onnx.load(qdq_path)
    inits = {t.name: t for t in q.graph.initializer}
    producer = {o: n for n in q.graph.node for o in n.output}
    float_inits = {t.name: numpy_helper.to_array(t) for t in float_model.graph.initializer}
    float_convs = {n.name: n for n in float_model.graph.node if n.op_type == "Conv"}
    fixed, shifts, biases = 0, [], []
    for n in q.graph.node:
        f = float_convs.get(n.name)
        if n.op_type != "Conv" or f is None or len(n.input) < 3 or f.input[0] not in means:
            continue
        wdq, bdq = producer.get(n.input[1]), producer.get(n.input[2])
        if wdq is None or bdq is None or wdq.op_type != "DequantizeLinear" or bdq.op_type != "DequantizeLinear":
            continue  # kept float
        wq = numpy_helper.to_array(inits[wdq.input[0]]).astype(np.float64)
        ws = numpy_helper.to_array(inits[wdq.input[1]]).astype(np.float64)
        wz = numpy_helper.to_array(inits[wdq.input[2]]).astype(np.float64) if len(wdq.input) > 2 else 0.0
        shape = (-1,) + (1,) * (wq.ndim - 1)
        w_deq = (wq - np.reshape(wz, shape) if np.ndim(wz) else wq - wz) * np.reshape(ws, shape)
        w = float_inits[f.input[1]].astype(np.float64)
        groups = next((a.i for a in f.attribute if a.name == "group"), 1)
        mu = np.asarray(means[f.input[0]], dtype=np.float64)
        oc, icg = w.shape[0], w.shape[1]
        mu_oc = mu.reshape(groups, icg)[np.arange(oc) // (oc // groups)]  # [oc, icg]: each output's input channels
        shift = ((w_deq - w).sum(axis=(2, 3)) * mu_oc).sum(axis=1)
        b_int = numpy_helper.to_array(inits[bdq.input[0]]).astype(np.float64)
        b_scale = numpy_helper.to_array(inits[bdq.input[1]]).astype(np.float64)
        new = np.round((b_int * b_scale - shift) / b_scale)
        new = np.clip(new, np.iinfo(np.int32).min, np.iinfo(np.int32).max).astype(np.int32)
        inits[bdq.input[0]].CopyFrom(numpy_helper.from_array(new, bdq.input[0]))
        fixed += 1
        shifts.append(np.abs(shift).mean())
        biases.append(np.abs(b_int * b_scale).mean())
    onnx.save(q, qdq_path)
    return fixed, float(np.mean(shifts) / max(np.mean(biases), 1e-12)) if shifts else 0.0


QTYPES = {"quint8": QuantType.QUInt8, "qint8": QuantType.QInt8}
METHODS = {"minmax": CalibrationMethod.MinMax, "entropy": CalibrationMethod.Entropy,
           "percentile": CalibrationMethod.Percentile}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="models/yolo11n-pose-dynamic.onnx", help="fp32 model (dynamic H/W export)")
    ap.add_argument("--out", default="models/yolo11n-pose-int8.onnx")
    ap.add_argument("--record", help="JSON record of how the model was made (default: OUT with .json)")
    ap.add_argument("--calib-jsonl", help="poses.jsonl of `omobot eval-falls --split train` (names the images)")
    ap.add_argument("--dataset", help="folder the jsonl image paths are relative to")
    ap.add_argument("--calib-images", nargs="*", help="calibration images, folders or text lists")
    ap.add_argument("--count", type=int, default=200, help="calibration images, evenly spaced in name order (0 = all)")
    ap.add_argument("--size", type=int, default=640, help="letterbox long side")
    ap.add_argument("--cut", choices=CUTS, default="head-cls", help="how much of the head stays float")
    ap.add_argument("--float-blocks", default="0,1,2",
                    help="backbone blocks /model.k/ kept float (comma-separated; '' = none): the first blocks add the "
                         "most int8 error and, with few channels, gain little from int8")
    ap.add_argument("--exclude", nargs="*", default=[], help="extra node names kept float")
    ap.add_argument("--exclude-prefix", nargs="*", default=[],
                    help="also keep float every node whose name starts with one of these (e.g. /model.10/)")
    ap.add_argument("--op-types", nargs="*", default=[],
                    help="quantize only these op types (e.g. Conv MatMul); default: every op type ORT quantizes")
    ap.add_argument("--calib-method", choices=METHODS, default="percentile")
    ap.add_argument("--percentile", type=float, default=99.999, help="for --calib-method percentile")
    ap.add_argument("--activation-type", choices=QTYPES, default="quint8")
    ap.add_argument("--weight-type", choices=QTYPES, default="qint8")
    ap.add_argument("--no-per-channel", action="store_true", help="per-tensor weights (default: per channel)")
    ap.add_argument("--no-preprocess", action="store_true", help="skip onnxruntime quant_pre_process")
    ap.add_argument("--cache", help="calibration range cache (JSON): reused if it exists, written otherwise "
                                    "(only valid for the same model, images and calibration method)")
    ap.add_argument("--bias-images", type=int, default=64,
                    help="calibration images (evenly spaced among them) for the bias correction of the int8 "
                         "weights (0 = none)")
    args = ap.parse_args()

    t0 = time.time()
    paths = list_images(args)
    print(f"{len(paths)} calibration images, cut {args.cut}, {args.calib_method}, "
          f"activations {args.activation_type}, weights {args.weight_type}", flush=True)
    src = onnx.load(args.model)
    input_name = src.graph.input[0].name

    with tempfile.TemporaryDirectory(prefix="q8.") as tmp:
        to_quantize = args.model
        if not args.no_preprocess:
            to_quantize = os.path.join(tmp, "pre.onnx")
            # ONNX shape inference + ORT basic graph optimization; the symbolic shape inference of
            # quant_pre_process cannot finish on the dynamic H/W head (Range/Expand of the anchors), so it is skipped.
            print("pre-processing (onnx shape inference, graph optimization)", flush=True)
            quant_pre_process(args.model, to_quantize, skip_optimization=False, skip_symbolic_shape=True)
        pre = onnx.load(to_quantize)
        args.exclude_prefix = [f"/model.{int(k)}/" for k in args.float_blocks.split(",") if k.strip()] + list(
            args.exclude_prefix)
        exclude = excluded_nodes(pre, args.cut)
        present = [n.name for n in pre.graph.node]
        missing = [n for n in args.exclude if n not in present]
        missing += [p for p in args.exclude_prefix if not any(n.startswith(p) for n in present)]
        if missing:
            sys.exit(f"--exclude / --exclude-prefix match no node of the graph: {missing}")
        extra_nodes = list(args.exclude) + [n for n in present for p in args.exclude_prefix if n.startswith(p)]
        exclude += [n for n in dict.fromkeys(extra_nodes) if n not in exclude]
        print(f"{len(exclude)} of {len(pre.graph.node)} nodes kept float", flush=True)
        # (MinMax keeps only per-tensor ReduceMin/ReduceMax scalars per image, so no CalibMaxIntermediateOutputs:
        # in onnxruntime 1.32 that option drops the collected ranges instead of merging them.)
        extra = {}
        if args.calib_method != "minmax":
            # Histogram calibrators keep every activation of every image of a collection and stack them, which
            # fails for rect images of different shapes: feed them one image per collection (histograms merge).
            # Ranges are asymmetric (uint8 activations after SiLU are mostly >= 0).
            extra["CalibStridedMinMax"] = 1
            extra["CalibTensorRangeSymmetric"] = False
        if args.calib_method == "percentile":
            extra["CalibPercentile"] = args.percentile
        quantize_static(
            to_quantize, args.out, LetterboxReader(paths, input_name, args.size),
            quant_format=QuantFormat.QDQ, per_channel=not args.no_per_channel,
            activation_type=QTYPES[args.activation_type], weight_type=QTYPES[args.weight_type],
            calibrate_method=METHODS[args.calib_method], nodes_to_exclude=exclude,
            op_types_to_quantize=args.op_types or None,
            calibration_cache_path=args.cache, extra_options=extra)
        bias = {"images": 0}
        if args.bias_images:
            idx = np.unique(np.linspace(0, len(paths) - 1, min(args.bias_images, len(paths))).round().astype(int))
            print(f"bias correction: input means of every conv on {len(idx)} calibration images", flush=True)
            means = conv_input_means(pre, [paths[i] for i in idx], input_name, args.size)
            fixed, rel = correct_biases(args.out, pre, means)
            bias = {"images": len(idx), "convs": fixed, "mean_abs_shift_over_mean_abs_bias": round(rel, 5)}
            print(f"  corrected {fixed} convs (mean |shift| / mean |bias| = {rel:.4f})", flush=True)

    # The quantized graph must stay dynamic in batch, height and width like the fp32 export.
    out = onnx.load(args.out)
    dims = [d.dim_param or d.dim_value for d in out.graph.input[0].type.tensor_type.shape.dim]
    out_dims = [d.dim_param or d.dim_value for d in out.graph.output[0].type.tensor_type.shape.dim]
    ort.InferenceSession(args.out, providers=["CPUExecutionProvider"])  # loads
    digest = sha256(args.out)
    record = {
        "generator": "scripts/quantize_int8.py",
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "model": os.path.basename(args.out), "sha256": digest, "bytes": os.path.getsize(args.out),
        "input": {"name": input_name, "shape": dims}, "output": out_dims,
        "source_model": os.path.basename(args.model), "source_sha256": sha256(args.model),
        "onnxruntime": ort.__version__, "onnx": onnx.__version__, "opencv": cv2.__version__,
        "quantization": {"api": "onnxruntime.quantization.quantize_static", "format": "QDQ",
                         "activation_type": args.activation_type, "weight_type": args.weight_type,
                         "per_channel": not args.no_per_channel, "reduce_range": False,
                         "calibrate_method": args.calib_method, "extra_options": extra,
                         **({"percentile": args.percentile} if args.calib_method == "percentile" else {}),
                         "op_types_to_quantize": args.op_types or "all",
                         "bias_correction": bias,
                         "pre_process": not args.no_preprocess, "cut": args.cut,
                         "float_blocks": args.float_blocks, "exclude_prefix": args.exclude_prefix,
                         "exclude_extra": args.exclude,
                         "nodes_to_exclude": exclude},
        "calibration": {"count": len(paths),
                        "chosen": (f"{args.count} evenly spaced in name order" if args.count else "all")
                        + (f" of the images named by {os.path.basename(args.calib_jsonl)}" if args.calib_jsonl else ""),
                        "preprocess": f"OpenCV BGR->RGB, LetterBox auto=True (long side {args.size}, stride 32, "
                                      "pad 114, INTER_LINEAR, centred), float32 /255, NCHW batch 1",
                        "images": [os.path.relpath(p, args.dataset) if args.dataset else p for p in paths]},
    }
    record_path = args.record or os.path.splitext(args.out)[0] + ".json"
    with open(record_path, "w") as f:
        json.dump(record, f, indent=1)
    print(f"wrote {args.out} ({os.path.getsize(args.out)} bytes, input {dims}, output {out_dims}) "
          f"in {time.time() - t0:.0f} s\nsha256 {digest}\nrecord {record_path}")


if __name__ == "__main__":
    main()
