#!/usr/bin/env python3
"""Writes the seed corpora for the fuzz targets into fuzz/seeds/<target>/.

Each seed is a small valid (or nearly valid) file of its format, written from the format's
specification with the standard library only, so the fuzzers start past the magic numbers and
header parsers and spend their time on the interesting branches. Deterministic: running it
again gives the same files.
"""
import gzip
import os
import struct
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "seeds")


def put(target, name, data):
    d = os.path.join(ROOT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def gz(b):
    return gzip.compress(b, mtime=0)


# Sample types: (numpy kind+size, struct code, nrrd name, nifti code, mrc mode)
TYPES = [
    ("i1", "b", "int8", 256, 0),
    ("u1", "B", "uchar", 2, None),
    ("i2", "h", "short", 4, 1),
    ("u2", "H", "ushort", 512, 6),
    ("i4", "i", "int", 8, None),
    ("u4", "I", "uint", 768, None),
    ("i8", "q", "longlong", 1024, None),
    ("u8", "Q", "ulonglong", 1280, None),
    ("f2", "e", None, None, 12),
    ("f4", "f", "float", 16, 2),
    ("f8", "d", "double", 64, None),
]


def samples(code, n, endian="<"):
    vals = [(i * 7) % 23 for i in range(n)]
    if code in "bhiq":
        vals = [v - 11 for v in vals]
    if code in "efd":
        vals = [v * 0.5 - 3.25 for v in vals]
    return struct.pack(endian + code * n, *vals)


def npy():
    dims = (2, 3, 4)
    for kind, code, *_ in TYPES:
        for endian, ch in (("<", "<"), (">", ">")):
            if kind[1] == "1":
                ch = "|"
            for fortran in (False, True):
                for shape in (dims, (5,), (3, 4), (1, 2, 3, 1)):
                    n = 1
                    for s in shape:
                        n *= s
                    header = "{'descr': '%s%s', 'fortran_order': %s, 'shape': (%s), }" % (
                        ch, kind, fortran, "".join("%d, " % s for s in shape))
                    for version in (1, 2):
                        lenlen = 2 if version == 1 else 4
                        pad = (-(10 + (lenlen - 2) + len(header) + 1)) % 64
                        h = (header + " " * pad + "\n").encode()
                        pre = b"\x93NUMPY" + bytes([version, 0])
                        pre += struct.pack("<H" if version == 1 else "<I", len(h))
                        data = pre + h + samples(code, n, endian)
                        name = "%s%s_%s_%s_v%d" % (
                            "be" if endian == ">" else "le", kind,
                            "F" if fortran else "C", "x".join(map(str, shape)), version)
                        if shape == dims or kind in ("f4", "i2"):
                            put("npy", name + ".npy", data)
                            if version == 1 and not fortran and shape == dims:
                                put("npy", name + ".npy.gz", gz(data))


def nrrd():
    dims = (4, 3, 2)
    n = 24
    for kind, code, name, *_ in TYPES:
        if name is None:
            continue
        for endian in ("little", "big"):
            e = "<" if endian == "little" else ">"
            raw = samples(code, n, e)
            for enc in ("raw", "gzip", "ascii", "hex"):
                if enc == "raw":
                    body = raw
                elif enc == "gzip":
                    body = gz(raw)
                elif enc == "ascii":
                    vals = struct.unpack(e + code * n, raw)
                    body = (" ".join(str(v) for v in vals) + "\n").encode()
                else:
                    body = (raw.hex() + "\n").encode()
                head = ("NRRD0004\n# a comment\ntype: %s\ndimension: 3\nsizes: 4 3 2\n"
                        "endian: %s\nencoding: %s\nspace directions: (0.5,0,0) (0,1,0) (0,0,2)\n"
                        "key:=value\n\n" % (name, endian, enc))
                if enc != "raw" and endian == "big" and kind not in ("i2", "f4"):
                    continue
                put("nrrd", "%s_%s_%s.nrrd" % (name, endian, enc), head.encode() + body)
    raw = samples("h", n)
    variants = {
        "spacings": "NRRD0005\ntype: int16\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n"
                    "endian: little\nspacings: 1 2 3\n\n",
        "dim2": "NRRD0001\ntype: short\ndimension: 2\nsizes: 12 2\nencoding: raw\n"
                "endian: little\n\n",
        "dim4": "NRRD0004\ntype: short\ndimension: 4\nsizes: 1 4 3 2\nencoding: raw\n"
                "endian: little\nspace directions: none (1,0,0) (0,1,0) (0,0,1)\n\n",
        "byteskip": "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n"
                    "endian: little\nbyte skip: -1\n\n",
        "lineskip": "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n"
                    "endian: little\nline skip: 1\n\nskipped line\n",
        "detached": "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n"
                    "endian: little\ndata file: v.raw\n",
        "crlf": "NRRD0004\r\ntype: short\r\ndimension: 3\r\nsizes: 4 3 2\r\nencoding: raw\r\n"
                "endian: little\r\n\r\n",
    }
    for k, h in variants.items():
        body = b"" if k == "detached" else raw
        put("nrrd", "v_%s.nrrd" % k, h.encode() + body)


def nifti_bytes(dim, datatype, bitpix, pixdim, slope, inter, data, endian="<", vox=352.0,
                magic=b"n+1\x00"):
    h = bytearray(352)
    struct.pack_into(endian + "i", h, 0, 348)
    struct.pack_into(endian + "h", h, 40, len(dim))
    for i, d in enumerate(dim):
        struct.pack_into(endian + "h", h, 42 + 2 * i, d)
    struct.pack_into(endian + "h", h, 70, datatype)
    struct.pack_into(endian + "h", h, 72, bitpix)
    struct.pack_into(endian + "f", h, 76, 1.0)
    for i, p in enumerate(pixdim):
        struct.pack_into(endian + "f", h, 80 + 4 * i, p)
    struct.pack_into(endian + "f", h, 108, vox)
    struct.pack_into(endian + "f", h, 112, slope)
    struct.pack_into(endian + "f", h, 116, inter)
    h[344:348] = magic
    return bytes(h) + data


def nifti():
    for kind, code, _, dt, _ in TYPES:
        if dt is None:
            continue
        size = struct.calcsize(code)
        for e in ("<", ">"):
            data = samples(code, 24, e)
            b = nifti_bytes([4, 3, 2], dt, 8 * size, [0.5, 1.0, 2.0], 0.0, 0.0, data, e)
            tag = "le" if e == "<" else "be"
            put("nifti", "%s_%s.nii" % (kind, tag), b)
            if kind == "i2":
                put("nifti", "%s_%s.nii.gz" % (kind, tag), gz(b))
                put("nifti", "%s_%s_scaled.nii" % (kind, tag),
                    nifti_bytes([4, 3, 2], dt, 16, [0.5, -0.7, 2.0], 2.0, 10.0, data, e))
                put("nifti", "%s_%s_4d.nii" % (kind, tag),
                    nifti_bytes([4, 3, 2, 1], dt, 16, [1, 1, 1, 1], 1.0, 0.0, data, e))
                put("nifti", "%s_%s_2d.nii" % (kind, tag),
                    nifti_bytes([12, 2], dt, 16, [1, 1], 1.0, 0.0, data, e))
                put("nifti", "%s_%s_ext.nii" % (kind, tag),
                    nifti_bytes([4, 3, 2], dt, 16, [1, 1, 1], 1.0, 0.0,
                                b"\x01\x00\x00\x00" + b"\x00" * 12 + data, e, vox=368.0))
    put("nifti", "ni1.nii", nifti_bytes([4, 3, 2], 4, 16, [1, 1, 1], 0.0, 0.0, b"", "<",
                                       magic=b"ni1\x00"))


def mrc_bytes(n, mode, data, mapping=(1, 2, 3), ext=b"", endian="<", stamp=b"\x44\x44",
              imod=None):
    h = bytearray(1024)
    for i in range(3):
        struct.pack_into(endian + "i", h, 4 * i, n[i])
        struct.pack_into(endian + "i", h, 28 + 4 * i, n[i])
        struct.pack_into(endian + "f", h, 40 + 4 * i, float(n[i]))
        struct.pack_into(endian + "i", h, 64 + 4 * i, mapping[i])
    struct.pack_into(endian + "i", h, 12, mode)
    struct.pack_into(endian + "i", h, 92, len(ext))
    if imod is not None:
        struct.pack_into(endian + "i", h, 152, 1146047817)
        struct.pack_into(endian + "i", h, 156, imod)
    h[208:212] = b"MAP "
    h[212:214] = stamp
    return bytes(h) + ext + data


def mrc():
    for kind, code, _, _, mode in TYPES:
        if mode is None:
            continue
        for e, stamp in (("<", b"\x44\x44"), (">", b"\x11\x11")):
            data = samples(code, 24, e)
            tag = "le" if e == "<" else "be"
            put("mrc", "mode%d_%s.mrc" % (mode, tag), mrc_bytes((4, 3, 2), mode, data, endian=e,
                                                           stamp=stamp))
    data = samples("h", 24)
    put("mrc", "perm.mrc", mrc_bytes((2, 4, 3), 1, data, mapping=(3, 1, 2)))
    put("mrc", "zeromap.mrc", mrc_bytes((4, 3, 2), 1, data, mapping=(0, 0, 0)))
    put("mrc", "ext.mrc", mrc_bytes((4, 3, 2), 1, data, ext=b"\x07" * 64))
    put("mrc", "imod_u8.mrc", mrc_bytes((4, 3, 2), 0, bytes(range(24)), imod=0))
    put("mrc", "imod_i8.mrc", mrc_bytes((4, 3, 2), 0, bytes(range(24)), imod=1))
    put("mrc", "v.map.gz", gz(mrc_bytes((4, 3, 2), 2, samples("f", 24))))


def pdb():
    atom = "%-6s%5d %-4s%1s%3s %1s%4d%1s   %8.3f%8.3f%8.3f%6.2f%6.2f          %2s\n"
    lines = [
        ("ATOM", 1, " N  ", " ", "ALA", "A", 1, " ", 1.0, 2.0, 3.0, 1.0, 20.0, " N"),
        ("ATOM", 2, " CA ", " ", "ALA", "A", 1, " ", 2.4, 2.1, 3.2, 1.0, 20.0, " C"),
        ("ATOM", 3, " O  ", "A", "ALA", "A", 1, " ", 3.1, 1.0, 2.7, 0.5, 20.0, " O"),
        ("HETATM", 4, "FE  ", " ", "HEM", "A", 2, " ", 2.0, 2.5, 3.0, 0.5, 20.0, "FE"),
        ("HETATM", 5, " S  ", " ", "SO4", "B", 3, "A", -4.0, 0.0, 1.5, 1.0, 30.0, " S"),
    ]
    text = "HEADER    TEST\nREMARK   1 seed\n" + "".join(atom % l for l in lines) + "END\n"
    put("pdb", "small.pdb", text.encode())
    put("pdb", "small.ent.gz", gz(text.encode()))
    put("pdb", "models.pdb", ("MODEL        1\n" + "".join(atom % l for l in lines[:2]) +
                              "ENDMDL\nMODEL        2\n" + "".join(atom % l for l in lines[2:]) +
                              "ENDMDL\nEND\n").encode())
    put("pdb", "noelement.pdb", "".join((atom % l)[:66] + "\n" for l in lines).encode())
    put("pdb", "crlf.pdb", text.replace("\n", "\r\n").encode())


def raw():
    # 12-byte layout prefix (see fuzz_targets/raw.rs): dims u16 x3, type index, endian, offset.
    for ti, (kind, code, *_) in enumerate(TYPES):
        for offset in (0, 3):
            head = struct.pack("<HHHBBI", 4, 3, 2, ti, 0, offset)
            put("raw", "%s_off%d" % (kind, offset), head + b"\x00" * offset + samples(code, 24))


def transfer_function():
    put("transfer_function", "ct.tf",
        b"# CT bone\n-1000 0 0 0 0\n\n300, 1.0, 0.85, 0.7, 0.02  # soft\n1500\t1 1 1 0.5\n")
    put("transfer_function", "one.tf", b"0 1 1 1 1\n")
    put("transfer_function", "exp.tf", b"-1e30 0 0 0 0\n1e-3 1e2 2.5E-1 .5 7\n3.4e38 1 1 1 1\n")
    put("transfer_function", "many.tf",
        "".join("%d %g %g %g %g\n" % (i, i / 64, 1 - i / 64, 0.5, 0.01 * i)
                for i in range(64)).encode())
    put("transfer_function", "bad.tf", b"1 2 3 4\n1 0 x 0 0\n2,2,2,2,2,2\n")


def main():
    for f in (npy, nrrd, nifti, mrc, pdb, raw, transfer_function):
        f()
    total = sum(len(fs) for _, _, fs in os.walk(ROOT))
    print("wrote %d seeds under %s" % (total, ROOT), file=sys.stderr)


if __name__ == "__main__":
    main()
