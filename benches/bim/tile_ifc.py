#!/usr/bin/env python3
"""Tiles an IFC file N times into one model: every copy gets fresh #ids and fresh
GlobalIds and shares the original IfcProject, so the result is one valid model
with N sites (duplex.ifc × 20 ≈ 50 MB). Usage: tile_ifc.py IN N OUT"""
import hashlib, re, sys

CHARS = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$"

def guid(seed: str) -> str:
    n = int.from_bytes(hashlib.sha256(seed.encode()).digest()[:16], "big")
    out = []
    for _ in range(22):
        out.append(CHARS[n & 63])
        n >>= 6
    return "".join(reversed(out))

def main():
    src, n, dst = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    text = open(src, encoding="latin-1").read()
    head, rest = text.split("DATA;", 1)
    data, tail = rest.rsplit("ENDSEC;", 1)
    records = [r for r in re.split(r";\s*\n", data) if r.strip()]
    ids = [int(m.group(1)) for r in records if (m := re.match(r"\s*#(\d+)\s*=", r))]
    offset = max(ids) + 1
    project = next(int(re.match(r"\s*#(\d+)", r).group(1)) for r in records if "IFCPROJECT(" in r.upper())
    ref = re.compile(r"#(\d+)")
    gid = re.compile(r"^(\s*#\d+\s*=\s*IFC\w+\(\s*)'([0-9A-Za-z_$]{22})'")
    with open(dst, "w", encoding="latin-1") as out:
        out.write(head + "DATA;\n")
        for k in range(n):
            shift = k * offset
            for r in records:
                if k > 0 and "IFCPROJECT(" in r.upper():
                    continue
                if k > 0:
                    r = ref.sub(lambda m: "#%d" % (int(m.group(1)) + (0 if int(m.group(1)) == project else shift)), r)
                    r = gid.sub(lambda m: m.group(1) + "'" + guid(f"{m.group(2)}/{k}") + "'", r)
                out.write(r.strip() + ";\n")
        out.write("ENDSEC;" + tail)

if __name__ == "__main__":
    main()
