#!/usr/bin/env python3
"""Writes the guide's example meshes (run from this folder: python3 make-examples.py).

They stand in for a user's own files, so they look like CAD exports: coarse, with
long thin triangles that no CP solve could start from (the tutorials remesh them).

- roof.obj: a saddle roof 20 m x 12 m in plan, 1.2 m rise and fall at the edges,
  exported in millimetres; 20 x 3 grid cells of 1 m x 4 m, each split in two.
- tower.obj: a hyperboloid tower, 30 m high, 12 m across at the foot and top and
  9 m at the waist, in metres; 16 strips around and 5 rings up (an open tube: two
  boundary loops).
"""
import math


def write_obj(path, header, vertices, faces):
    with open(path, "w") as f:
        f.write(header)
        for v in vertices:
            f.write("v %.4f %.4f %.4f\n" % v)
        for a, b, c in faces:
            f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))


def roof():
    nx, ny, lx, ly = 20, 3, 20000.0, 12000.0
    verts = []
    for j in range(ny + 1):
        for i in range(nx + 1):
            x = -lx / 2 + lx * i / nx
            y = -ly / 2 + ly * j / ny
            z = 1200.0 * ((x / (lx / 2)) ** 2 - (y / (ly / 2)) ** 2)
            verts.append((x, y, z))
    faces = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            b, c, d = a + 1, a + nx + 2, a + nx + 1
            faces += [(a, b, c), (a, c, d)] if (i + j) % 2 == 0 else [(a, b, d), (b, c, d)]
    write_obj("roof.obj", "# saddle roof 20 m x 12 m, millimetres (docs/guide/examples/make-examples.py)\n", verts, faces)


def tower():
    around, up, height = 16, 5, 30000.0 / 1000.0
    verts = []
    for k in range(up + 1):
        z = height * k / up
        t = (z - height / 2) / (height / 2)
        r = 4.5 * math.sqrt(1.0 + (math.sqrt((6.0 / 4.5) ** 2 - 1.0) * t) ** 2)
        twist = 0.15 * k
        for i in range(around):
            a = 2 * math.pi * i / around + twist
            verts.append((r * math.cos(a), r * math.sin(a), z))
    faces = []
    for k in range(up):
        for i in range(around):
            a = k * around + i
            b = k * around + (i + 1) % around
            c, d = b + around, a + around
            faces += [(a, b, c), (a, c, d)]
    write_obj("tower.obj", "# hyperboloid tower 30 m high, metres (docs/guide/examples/make-examples.py)\n", verts, faces)


roof()
tower()
