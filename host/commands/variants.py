"""``djsm variants``: the presets and the features a ``--variant`` is made of."""

from __future__ import annotations

import argparse
import json

from protocol import FEATURES

from host.lab.presets import DEFAULT, DEFAULT_PRESET, presets

NAME = "variants"
HELP = "list the variant presets and features (--variant PRESET[+feature|-feature ...])"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print them as JSON")


def listing() -> dict[str, object]:
    """Presets (``default`` first, as the preset it points to) and features, as data."""
    target = next(p for p in presets() if p.name == DEFAULT_PRESET)
    rows = [{"name": DEFAULT, "features": sorted(target.features), "summary": f"the recommended preset: {target.name}",
             "is": target.name}]
    rows += [{"name": p.name, "features": sorted(p.features), "summary": p.summary} for p in presets()]
    feats = [{"name": f.name, "bit": f.bit, "needs": list(f.needs), "summary": f.summary} for f in FEATURES]
    return {"presets": rows, "features": feats,
            "grammar": "PRESET[+feature|-feature ...], e.g. paper+ban+closed or default-untried"}


def main(args: argparse.Namespace) -> int:
    data = listing()
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f"--variant {data['grammar']}\n\npresets:")
    for p in data["presets"]:  # type: ignore[attr-defined]
        print(f"  {p['name']:<12} {p['summary']}")
        print(f"  {'':<12} features: {' '.join(p['features']) or '(none)'}")
    print("\nfeatures (+name switches one on, -name off):")
    for f in data["features"]:  # type: ignore[attr-defined]
        needs = f" (needs {', '.join(f['needs'])})" if f["needs"] else ""
        print(f"  {f['name']:<12} {f['summary']}{needs}")
    return 0
