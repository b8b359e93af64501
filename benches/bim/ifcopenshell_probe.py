#!/usr/bin/env python3
"""IfcOpenShell's side of the comparison: open the file, mesh every element with
the geometry iterator (world coordinates, all cores), print JSON figures."""
import json, multiprocessing, resource, sys, time
import ifcopenshell, ifcopenshell.geom

t0 = time.perf_counter()
f = ifcopenshell.open(sys.argv[1])
t1 = time.perf_counter()
s = ifcopenshell.geom.settings()
s.set("use-world-coords", True)
it = ifcopenshell.geom.iterator(s, f, multiprocessing.cpu_count())
meshes = 0
if it.initialize():
    while True:
        shape = it.get()
        meshes += 1
        if not it.next():
            break
t2 = time.perf_counter()
print(json.dumps({"parse_ms": (t1 - t0) * 1e3, "geometry_ms": (t2 - t1) * 1e3,
                  "total_ms": (t2 - t0) * 1e3, "meshes": meshes,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3}))
