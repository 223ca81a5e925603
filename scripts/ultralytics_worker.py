#!/usr/bin/env python3
"""Ultralytics' predictor as a timing worker for `omobot bench --vs-ultralytics PYTHON`.

Loads MODEL (an ONNX pose export) with `ultralytics.YOLO(MODEL, task="pose")` and answers one
JSON line per request line on stdin:

  {"image": PATH}  ->  {"ms": <predict wall time>, "inference_ms": <its ONNX Runtime run>, "persons": N, "scores": [...]}
  {"quit": true}   ->  exits

The time is `YOLO.predict(PATH, imgsz, conf, iou)` end to end, as a user of Ultralytics would
call it: reading and decoding the file, letterbox (rect on a dynamic-shape model), ONNX Runtime,
NMS and scaling back. `inference_ms` is the predictor's own timing of the model call
(`result.speed["inference"]`: the ONNX Runtime session run and its tensor conversions). The first line written is {"ready": true, "ultralytics": VERSION,
"onnxruntime": VERSION}. Errors are answered as {"error": MESSAGE}; the worker goes on.

Needs a venv with `pip install ultralytics onnxruntime==1.32.0` (not part of CI). Nothing is
downloaded: the model file is local and Ultralytics' settings sync is turned off.
"""
import argparse
import json
import os
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--imgsz", type=int, default=640)
    ap.add_argument("--conf", type=float, default=0.25)
    ap.add_argument("--iou", type=float, default=0.7)
    args = ap.parse_args()
    os.environ.setdefault("YOLO_OFFLINE", "1")
    # Ultralytics prints to stdout; the protocol owns it, everything else goes to stderr.
    out = sys.stdout
    sys.stdout = sys.stderr
    import onnxruntime
    import ultralytics
    from ultralytics import YOLO, settings

    try:
        settings.update({"sync": False})
    except Exception:  # older versions: no settings to change
        pass
    model = YOLO(args.model, task="pose")
    out.write(json.dumps({"ready": True, "ultralytics": ultralytics.__version__, "onnxruntime": onnxruntime.__version__}) + "\n")
    out.flush()
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        try:
            request = json.loads(line)
        except json.JSONDecodeError as e:
            out.write(json.dumps({"error": f"bad request: {e}"}) + "\n")
            out.flush()
            continue
        if request.get("quit"):
            return 0
        try:
            t0 = time.perf_counter()
            result = model.predict(request["image"], imgsz=args.imgsz, conf=args.conf, iou=args.iou, verbose=False)[0]
            ms = (time.perf_counter() - t0) * 1e3
            scores = [float(s) for s in result.boxes.conf.tolist()] if result.boxes is not None else []
            inference_ms = (getattr(result, "speed", None) or {}).get("inference")
            out.write(json.dumps({"ms": ms, "inference_ms": inference_ms, "persons": len(scores), "scores": scores}) + "\n")
        except Exception as e:  # reported to the caller, which counts it
            out.write(json.dumps({"error": f"{type(e).__name__}: {e}"}) + "\n")
        out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
