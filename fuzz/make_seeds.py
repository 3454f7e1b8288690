#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets into fuzz/corpus/<target>/.

Seeds are small pieces of real third-party meshes (the test meshes the tests read
through the folder CPMESH_MESHES names): the first
faces of each, renumbered, written in every format the targets read, plus the
repository's own configs. Run from anywhere: python3 fuzz/make_seeds.py
"""
import gzip, os, struct, sys
from pathlib import Path

FUZZ = Path(__file__).resolve().parent
ROOT = FUZZ.parent
MESHES = Path(os.environ.get("CPMESH_MESHES", ROOT.parent / "shared" / "meshes"))


def read_off(text):
    toks = [l.split("#")[0] for l in text.splitlines()]
    toks = " ".join(toks).split()
    assert toks[0] == "OFF"
    nv, nf = int(toks[1]), int(toks[2])
    p = 4
    verts = [tuple(float(x) for x in toks[p + 3 * i : p + 3 * i + 3]) for i in range(nv)]
    p += 3 * nv
    faces = []
    for _ in range(nf):
        n = int(toks[p])
        faces.append([int(x) for x in toks[p + 1 : p + 1 + n]])
        p += 1 + n
    return verts, faces


def read_ascii_stl(text, max_faces):
    verts, faces, index = [], [], {}
    cur = []
    for line in text.splitlines():
        w = line.split()
        if w[:1] == ["vertex"]:
            v = tuple(float(x) for x in w[1:4])
            if v not in index:
                index[v] = len(verts)
                verts.append(v)
            cur.append(index[v])
            if len(cur) == 3:
                faces.append(cur)
                cur = []
                if len(faces) >= max_faces:
                    break
    return verts, faces


def first_faces(verts, faces, n):
    """The first n faces, with only the vertices they use, renumbered."""
    faces = faces[:n]
    used = sorted({v for f in faces for v in f})
    new = {v: i for i, v in enumerate(used)}
    return [verts[v] for v in used], [[new[v] for v in f] for f in faces]


def obj(v, f):
    return ("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in v)
            + "".join("f " + " ".join(str(i + 1) for i in fa) + "\n" for fa in f)).encode()


def off(v, f):
    return (f"OFF\n{len(v)} {len(f)} 0\n" + "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in v)
            + "".join(f"{len(fa)} " + " ".join(map(str, fa)) + "\n" for fa in f)).encode()


def ply_header(fmt, v, f):
    return (f"ply\nformat {fmt} 1.0\ncomment fuzz seed\nelement vertex {len(v)}\n"
            "property double x\nproperty double y\nproperty double z\n"
            f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n").encode()


def ply_ascii(v, f):
    return ply_header("ascii", v, f) + ("".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in v)
            + "".join(f"{len(fa)} " + " ".join(map(str, fa)) + "\n" for fa in f)).encode()


def ply_binary(v, f, big):
    e = ">" if big else "<"
    out = ply_header("binary_big_endian" if big else "binary_little_endian", v, f)
    for p in v:
        out += struct.pack(e + "3d", *p)
    for fa in f:
        out += struct.pack(e + "B" + "i" * len(fa), len(fa), *fa)
    return out


def triangles(v, f):
    for fa in f:
        for k in range(1, len(fa) - 1):
            yield [v[fa[0]], v[fa[k]], v[fa[k + 1]]]


def stl_ascii(v, f):
    s = "solid seed\n"
    for t in triangles(v, f):
        s += "facet normal 0 0 0\nouter loop\n" + "".join(
            f"vertex {x!r} {y!r} {z!r}\n" for x, y, z in t) + "endloop\nendfacet\n"
    return (s + "endsolid seed\n").encode()


def stl_binary(v, f):
    ts = list(triangles(v, f))
    out = b"binary seed".ljust(80, b" ") + struct.pack("<I", len(ts))
    for t in ts:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *p) for p in t) + b"\0\0"
    return out


def main():
    if not MESHES.is_dir():
        sys.exit(f"no test meshes at {MESHES} (set CPMESH_MESHES)")
    sources = {}
    for name in ["ellipsoid.off", "pipe.off", "patch-13.off", "nefertiti.off", "double-torus-example.off"]:
        sources[name.split(".")[0]] = read_off((MESHES / name).read_text())
    sources["object"] = read_ascii_stl(gzip.open(MESHES / "object.stl.gz", "rt").read(), 60)
    pieces = {}
    for name, (v, f) in sources.items():
        for n in (4, 40):
            pieces[f"{name}-{n}"] = first_faces(v, f, n)
    writers = {
        "mesh_obj": [("obj", obj)],
        "mesh_off": [("off", off)],
        "mesh_ply_ascii": [("ply", ply_ascii)],
        "mesh_ply_binary": [("le.ply", lambda v, f: ply_binary(v, f, False)),
                            ("be.ply", lambda v, f: ply_binary(v, f, True))],
        "mesh_stl_ascii": [("stl", stl_ascii)],
        "mesh_stl_binary": [("stl", stl_binary)],
        "mesh_gzip": [("obj.gz", lambda v, f: gzip.compress(obj(v, f), mtime=0)),
                      ("off.gz", lambda v, f: gzip.compress(off(v, f), mtime=0))],
    }
    for target, ws in writers.items():
        d = FUZZ / "corpus" / target
        d.mkdir(parents=True, exist_ok=True)
        for name, (v, f) in pieces.items():
            for ext, w in ws:
                (d / f"{name}.{ext}").write_bytes(w(v, f))
    # The remesher and the solver: triangle meshes of at most 300 faces, as OBJ; the
    # remesh target's first byte picks the target (below 64: the input's faces).
    for target in ["remesh", "solve"]:
        d = FUZZ / "corpus" / target
        d.mkdir(parents=True, exist_ok=True)
        for name in ["ellipsoid", "pipe", "patch-13", "nefertiti", "object"]:
            v, f = sources[name]
            v, f = first_faces(v, [fa for fa in f if len(fa) == 3], 120)
            data = obj(v, f)
            if target == "remesh":
                (d / f"{name}-input-faces.obj").write_bytes(b"\x00" + data)
                (d / f"{name}-faces-401.obj").write_bytes(b"\x68" + data)
            else:
                (d / f"{name}.obj").write_bytes(data)
    d = FUZZ / "corpus" / "config"
    d.mkdir(parents=True, exist_ok=True)
    for c in sorted((ROOT / "configs").glob("*.toml")):
        (d / c.name).write_bytes(c.read_bytes())


main()
