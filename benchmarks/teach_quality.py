"""How well taught signatures find their object again: per colour and lighting.

Run ``python benchmarks/teach_quality.py`` (a few seconds); ``--help`` lists
the options. The README's "Teaching quality" tables are its output.

Data flow::

    tests/scenes.py build_scene(seed) --render--> base, darker, brighter, warm
        (seven objects in Pixy's recommended colours and a white one on a
        textured desk; shading, soft edges, sensor noise; see that module)
    per colour: pyxy.teach on the base image, from
        roi   = the middle half of the object's box (a box dragged on it), or
        point = the centre of the object's box (a button teach)
    per lighting: Pipeline({1: signature}, max_blocks=None).process(image)
        -> IoU of the largest block's box with the object's true box
        -> other blocks' total area / the object's area ("others")
    real photographs (astronaut, retina): the same figures against
        hand-drawn boxes, and the share of similar-hued regions selected
    hard photographs (tests/photo_objects.py: coffee, chelsea): objects on a
        background of their own hue, taught from a box around and a box
        inside each, with and without the negatives (discriminate=)
        -> share of the object kept, share of the background selected
    -> markdown tables on stdout (or, with --json, one JSON object per line)

The quality bar (issue 3) is IoU >= 0.85 with others <= 5 % in every cell;
tests/test_teach.py asserts it for seed 0, and the exit code is 1 if any
case of the four lightings misses it. ``--stress`` adds harsher lightings
(tests/scenes.py STRESS_LIGHTINGS) to show where teaching stops coping.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import pyxy  # noqa: E402
from photo_objects import OBJECTS, judge  # noqa: E402
from pyxy import sample  # noqa: E402
from pyxy.teach import teach  # noqa: E402
from scenes import COLOURS, LIGHTINGS, STRESS_LIGHTINGS, build_scene, iou  # noqa: E402

IOU_BAR = 0.85
OTHERS_BAR = 0.05
#: The hard photographs' bar (issue "a newcomer's day"): object kept, background selected.
KEEP_BAR = 0.85
BACKGROUND_BAR = 0.05
METHODS = {"roi": "a box on the middle half of the object", "point": "a point at its centre (button teach)"}

#: Hand-drawn boxes (left, top, right, bottom) on the astronaut photograph, as in tests/test_teach.py.
ASTRONAUT_BOXES = {
    "suit": (18, 204, 365, 511),
    "chest": (60, 330, 119, 389),
    "face": (200, 90, 249, 149),
    "hair": (165, 25, 284, 69),
    "brown tank": (400, 5, 434, 114),
}


def _box(block: pyxy.Block) -> tuple[int, int, int, int]:
    return (block.left, block.top, block.right, block.bottom)


def _share(classes: np.ndarray, box: tuple[int, int, int, int]) -> float:
    left, top, right, bottom = box
    return float(np.mean(classes[top : bottom + 1, left : right + 1] == 1))


def synthetic(seeds: list[int], lightings: list[str]) -> list[dict[str, Any]]:
    """One record per seed x method x colour x lighting."""
    records = []
    for seed in seeds:
        scene = build_scene(seed)
        images = {lighting: scene.render(lighting) for lighting in lightings}
        for method in METHODS:
            for colour in COLOURS:
                obj = scene.object(colour)
                region = {"roi": obj.inner_roi} if method == "roi" else {"point": obj.centre}
                sig = teach(images["base"], **region)  # type: ignore[arg-type]
                pipeline = pyxy.Pipeline({1: sig}, max_blocks=None, rules="exact")
                object_area = int(np.count_nonzero(obj.alpha >= 0.5))
                for lighting, image in images.items():
                    blocks = pipeline.process(image)
                    score = iou(_box(blocks[0]), obj.box) if len(blocks) else 0.0
                    others = sum(b.area or 0 for b in blocks[1:]) / object_area
                    records.append({
                        "type": "synthetic", "seed": seed, "method": method, "colour": colour,
                        "lighting": lighting, "hue": list(sig.hue), "saturation": list(sig.saturation),
                        "iou": round(score, 3), "others": round(others, 4),
                        "pass": bool(score >= IOU_BAR and others <= OTHERS_BAR),
                    })  # fmt: skip
    return records


def photographs() -> list[dict[str, Any]]:
    """The real-photograph cases."""
    records = []
    astronaut = sample.astronaut()
    regions = {name: box for name, box in ASTRONAUT_BOXES.items() if name != "suit"}
    cases = {"suit, box on the chest": {"roi": (60, 330, 60, 60)}, "suit, point on the arm": {"point": (100, 350)}}
    for case, region in cases.items():
        sig = teach(astronaut, **region)  # type: ignore[arg-type]
        blocks = pyxy.Pipeline({1: sig}, max_blocks=None, rules="exact").process(astronaut)
        classes = pyxy.classify(astronaut, {1: sig})
        records.append({
            "type": "photo", "image": "astronaut.png", "case": case, "hue": list(sig.hue),
            "saturation": list(sig.saturation), "iou": round(iou(_box(blocks[0]), ASTRONAUT_BOXES["suit"]), 3),
            "selected": {name: round(_share(classes, box), 3) for name, box in regions.items()},
        })  # fmt: skip
    flag = teach(astronaut, point=(30, 140))
    classes = pyxy.classify(astronaut, {1: flag})
    records.append({
        "type": "photo", "image": "astronaut.png", "case": "flag red stripe, point", "hue": list(flag.hue),
        "saturation": list(flag.saturation), "iou": None,
        "selected": {name: round(_share(classes, ASTRONAUT_BOXES[name]), 3) for name in ("chest", "face")},
    })  # fmt: skip
    bgr = cv2.imread(str(HERE.parent / "tests" / "data" / "retina.jpg"), cv2.IMREAD_COLOR)
    retina = cv2.cvtColor(cv2.resize(bgr, (400, 400), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB)
    ys, xs = np.nonzero(pyxy.hsv_full(retina)[..., 2] >= 40)
    disc = (int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max()))
    sig = teach(retina, point=(250, 250))
    blocks = pyxy.Pipeline({1: sig}, rules="exact").process(retina)
    records.append({
        "type": "photo", "image": "retina.jpg (400x400)", "case": "retina, point", "hue": list(sig.hue),
        "saturation": list(sig.saturation), "iou": round(iou(_box(blocks[0]), disc), 3), "selected": {},
    })  # fmt: skip
    return records


def hard_photographs() -> list[dict[str, Any]]:
    """Objects on a background of their own hue, from a box around and inside each, without and with negatives."""
    records = []
    for obj in OBJECTS:
        image = obj.rgb()
        for box in ("around", "inside"):
            roi = getattr(obj, box)
            row: dict[str, Any] = {"type": "hard", "image": obj.image, "object": obj.name, "about": obj.about}
            row.update({"box": box, "roi": list(roi)})
            for discriminate in (False, True):
                result = teach(image, roi=roi, report=True, discriminate=discriminate)
                kept, background = judge(result.selected, obj)
                key = "negatives" if discriminate else "region only"
                row[key] = {
                    "hue": list(result.signature.hue), "saturation": list(result.signature.saturation),
                    "value": list(result.signature.value), "kept": round(kept, 3),
                    "background": round(background, 4), "narrowed": result.narrowed,
                }  # fmt: skip
            new = row["negatives"]
            row["pass"] = bool(new["kept"] >= KEEP_BAR and new["background"] <= BACKGROUND_BAR)
            records.append(row)
    return records


def _print_hard(records: list[dict[str, Any]]) -> None:
    hard = [r for r in records if r["type"] == "hard"]
    print()
    print("Objects on a background of their own hue (tests/photo_objects.py): share of the object kept /")
    print("share of the background selected, taught from the region only and with the negatives:")
    print()
    print("| image | object | box | region only | with negatives | taught box (hue, saturation, value) |")
    print("| --- | --- | --- | ---: | ---: | --- |")
    for r in hard:
        old, new = r["region only"], r["negatives"]
        box = f"{new['hue'][0]}..{new['hue'][1]}, {new['saturation'][0]}..{new['saturation'][1]}"
        box += f", {new['value'][0]}..{new['value'][1]}" + ("" if new["narrowed"] else " (not narrowed)")
        mark = "" if r["pass"] else " (misses the bar)"
        print(
            f"| {r['image']} | {r['about']} | {r['box']} | {old['kept']:.0%} / {old['background']:.1%} | "
            f"{new['kept']:.0%} / {new['background']:.1%}{mark} | {box} |"
        )
    print()
    bar = f"object kept >= {KEEP_BAR:.0%}, background <= {BACKGROUND_BAR:.0%}"
    print(f"{sum(r['pass'] for r in hard)} of {len(hard)} cases meet the bar ({bar}).")


def _print_tables(records: list[dict[str, Any]], seeds: list[int], lightings: list[str]) -> None:
    synth = [r for r in records if r["type"] == "synthetic"]
    methods = " / ".join(METHODS)
    print(f"IoU of the largest block with the object's box, taught on the base image from {methods}:")
    for method, what in METHODS.items():
        print(f"- {method}: {what};")
    print(f"worst over seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}; the taught box is roi's.")
    print()
    print("| colour | taught hue | taught saturation | " + " | ".join(lightings) + " | others, worst |")
    print("| --- | --- | --- | " + " | ".join("---:" for _ in lightings) + " | ---: |")
    for colour in COLOURS:
        rows = [r for r in synth if r["colour"] == colour]
        first = next(r for r in rows if r["seed"] == seeds[0] and r["method"] == "roi")
        cells = []
        for lighting in lightings:
            parts = []
            for method in METHODS:
                here = [r for r in rows if r["lighting"] == lighting and r["method"] == method]
                worst = min(r["iou"] for r in here)
                extra = max(r["others"] for r in here)
                parts.append(f"{worst:.2f}" + (f" (+{extra:.0%} else)" if extra > OTHERS_BAR else ""))
            cells.append(" / ".join(parts))
        worst_others = max(r["others"] for r in rows)
        hue, sat = first["hue"], first["saturation"]
        head = f"| {colour} | {hue[0]}..{hue[1]} | {sat[0]}..{sat[1]} | "
        print(head + " | ".join(cells) + f" | {worst_others:.1%} |")
    print()
    bar = f"IoU >= {IOU_BAR}, others <= {OTHERS_BAR:.0%}"
    for name, group in (("the four lightings", LIGHTINGS), ("the stress lightings", STRESS_LIGHTINGS)):
        cases = [r for r in synth if r["lighting"] in group]
        if cases:
            print(f"{sum(r['pass'] for r in cases)} of {len(cases)} cases under {name} meet the bar ({bar}).")
    print()
    print("Real photographs (share of each hand-drawn region that the signature selects):")
    print()
    print("| image | taught from | hue | saturation | largest block IoU | selected |")
    print("| --- | --- | --- | --- | ---: | --- |")
    for r in records:
        if r["type"] != "photo":
            continue
        score = "" if r["iou"] is None else f"{r['iou']:.3f}"
        selected = ", ".join(f"{name} {share:.1%}" for name, share in r["selected"].items())
        hue, sat = r["hue"], r["saturation"]
        print(f"| {r['image']} | {r['case']} | {hue[0]}..{hue[1]} | {sat[0]}..{sat[1]} | {score} | {selected} |")
    _print_hard(records)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], metavar="N", help="scene seeds (default: 0)")
    parser.add_argument(
        "--stress", action="store_true", help="also much darker, much brighter and strong warm light (beyond the bar)"
    )
    parser.add_argument("--json", action="store_true", help="one JSON object per case on stdout")
    args = parser.parse_args(argv)
    lightings = list(LIGHTINGS) + (list(STRESS_LIGHTINGS) if args.stress else [])
    records = synthetic(args.seeds, lightings) + photographs() + hard_photographs()
    if args.json:
        for record in records:
            print(json.dumps(record))
    else:
        _print_tables(records, args.seeds, lightings)
    bar = [r for r in records if r["type"] == "synthetic" and r["lighting"] in LIGHTINGS]
    return 0 if all(r.get("pass", True) for r in bar) else 1


if __name__ == "__main__":
    sys.exit(main())
