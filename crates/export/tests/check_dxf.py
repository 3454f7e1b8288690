#!/usr/bin/env python3
"""Checks a DXF file with ezdxf, the strictest common reader.

Usage: check_dxf.py FILE [--circles]

Reads FILE with ezdxf.readfile (strict: a structure error raises), runs
doc.audit(), and prints one fact per line for the Rust tests to compare:

    version AC1015
    insunits 4
    layer NAME ACI                      (every layer table entry)
    count LAYER TYPE N                  (model-space entities per layer and type)
    closed LAYER N                      (closed LWPOLYLINEs per layer)
    circle LAYER cx cy cz nx ny nz r px py pz   (--circles: WCS centre, unit
                                        normal, radius, and the WCS point at
                                        OCS angle 0, via the circle's OCS)
    errors N / fixes N                  (audit results, each also listed)

Exits 1 if the audit reports any error or any fix, 2 if the file cannot be read.
"""
import sys
from collections import Counter

import ezdxf


def main() -> int:
    path = sys.argv[1]
    want_circles = "--circles" in sys.argv[2:]
    try:
        doc = ezdxf.readfile(path)
    except Exception as exc:  # DXFStructureError, IOError, ...
        print(f"unreadable {type(exc).__name__}: {exc}")
        return 2
    auditor = doc.audit()
    print("version", doc.dxfversion)
    print("insunits", doc.header.get("$INSUNITS", 0))
    for layer in doc.layers:
        print("layer", layer.dxf.name, layer.dxf.color)
    counts = Counter()
    closed = Counter()
    for e in doc.modelspace():
        layer = e.dxf.layer
        counts[(layer, e.dxftype())] += 1
        if e.dxftype() == "LWPOLYLINE" and e.closed:
            closed[layer] += 1
        if want_circles and e.dxftype() == "CIRCLE":
            ocs = e.ocs()
            c = ocs.to_wcs(e.dxf.center)
            n = ezdxf.math.Vec3(e.dxf.extrusion).normalize()
            p = next(iter(e.vertices([0.0])))
            print("circle", layer, *(f"{v:.17g}" for v in (*c, *n, e.dxf.radius, *p)))
    for (layer, kind), n in sorted(counts.items()):
        print("count", layer, kind, n)
    for layer, n in sorted(closed.items()):
        print("closed", layer, n)
    for err in auditor.errors:
        print("error-detail", err.code, err.message)
    for fix in auditor.fixes:
        print("fix-detail", fix.code, fix.message)
    print("errors", len(auditor.errors))
    print("fixes", len(auditor.fixes))
    return 1 if auditor.errors or auditor.fixes else 0


if __name__ == "__main__":
    sys.exit(main())
