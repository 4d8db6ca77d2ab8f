#!/usr/bin/env python3
"""Reads VTK frames written by sph with meshio (a reader this project did not write) and
prints what it found as JSON: for each file, the point count, the cell blocks, and every
point-data array's name, shape and values. `sph-scenes/tests/vtk_python_reader.rs` runs it
and compares the JSON with the frame it wrote."""
import json
import sys

import meshio


def describe(path):
    mesh = meshio.read(path)
    cells = [[block.type, int(len(block.data))] for block in mesh.cells]
    arrays = {}
    for name, data in mesh.point_data.items():
        arrays[name] = {"shape": list(data.shape), "values": data.reshape(-1).tolist()}
    return {
        "points": mesh.points.reshape(-1).tolist(),
        "point_count": int(len(mesh.points)),
        "cells": cells,
        "arrays": arrays,
    }


def main():
    out = {path: describe(path) for path in sys.argv[1:]}
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
