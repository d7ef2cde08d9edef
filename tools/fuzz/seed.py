#!/usr/bin/env python3
"""Seeds the fuzz corpora (fuzz/corpus/<target>/) from the repository's real fixtures.

Run from the repository root: python3 tools/fuzz/seed.py
Needs the PyPI packages zstandard and lz4 (to extract messages from compressed MCAP chunks).
"""
import os, struct, glob, shutil, subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIX = os.path.join(ROOT, "fixtures")
CORPUS = os.path.join(ROOT, "fuzz", "corpus")


def put(target, name, data):
    d = os.path.join(CORPUS, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def head(path, lines):
    with open(path, "rb") as f:
        return b"".join(f.readline() for _ in range(lines))


def records(buf, start=8):
    pos = start
    while pos + 9 <= len(buf):
        op = buf[pos]
        n = struct.unpack_from("<Q", buf, pos + 1)[0]
        body = buf[pos + 9 : pos + 9 + n]
        if len(body) < n:
            return
        yield op, body
        pos += 9 + n


def string(b, p):
    n = struct.unpack_from("<I", b, p)[0]
    return b[p + 4 : p + 4 + n], p + 4 + n


def mcap_contents(path):
    """(schemas {id: (name, encoding, data)}, channels {id: schema_id}, messages [(channel, data)])."""
    import zstandard, lz4.frame

    buf = open(path, "rb").read()
    schemas, channels, messages = {}, {}, []

    def visit(op, body):
        if op == 0x03:
            sid = struct.unpack_from("<H", body, 0)[0]
            name, p = string(body, 2)
            enc, p = string(body, p)
            data, p = string(body, p)
            schemas[sid] = (name, enc, data)
        elif op == 0x04:
            cid, sid = struct.unpack_from("<HH", body, 0)
            channels[cid] = sid
        elif op == 0x05:
            cid = struct.unpack_from("<H", body, 0)[0]
            messages.append((cid, body[22:]))
        elif op == 0x06:
            size = struct.unpack_from("<Q", body, 16)[0]
            comp, p = string(body, 28)
            n = struct.unpack_from("<Q", body, p)[0]
            data = body[p + 8 : p + 8 + n]
            if comp == b"zstd":
                data = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
            elif comp == b"lz4":
                data = lz4.frame.decompress(data)
            for op2, b2 in records(data, 0):
                visit(op2, b2)

    for op, body in records(buf):
        visit(op, body)
    return schemas, channels, messages


def main():
    shutil.rmtree(CORPUS, ignore_errors=True)
    # Text trajectories.
    put("csv_trajectory", "ublox", head(os.path.join(FIX, "ublox/gps_fix_head.csv"), 40))
    put("csv_trajectory", "canonical", head(os.path.join(FIX, "example-project/trajectory.csv"), 40))
    put("csv_trajectory", "sbet_decoded", head(os.path.join(FIX, "sbet/leeward_sbet.decoded.csv"), 20))
    put("csv_trajectory", "mapped", b"t,a,b,c\n100.0,45.1,9.1,120\n100.5,45.1001,9.1002,121\n101.0,45.1002,9.1004,122\n")
    for p in glob.glob(os.path.join(FIX, "sbet/*.out")) + glob.glob(os.path.join(FIX, "sbet/*.sbet")):
        put("sbet", os.path.basename(p), open(p, "rb").read()[: 136 * 20])
    # Events, one seed per format (the first byte picks the format).
    ev = open(os.path.join(FIX, "demo/events.csv"), "rb").read()
    samples = {
        1: ev,
        3: b"POS OUTPUT Utility\n(time in Sec, distance in Meters, position in Meters, lat, long in Degrees, orientation angles and SD in Degrees, velocity in Meter/Sec, position SD in Meters)\nTIME DISTANCE\n400825.1 0 1 2 3\n400825.3 0 1 2 3\n",
        4: b"(position in Meters, orientation in Degrees, lat, long in Deg)\nID #EVENT TIME(s) E N H O P K\nIMG1 1 400825.1 1 2 3 0.1 0.2 0.3\n",
        5: b"# InsSynchro version 3 export\r\n2021/03/22\t15:03:38.8000\t17\r\n2021/03/22\t15:03:39.8000\t18\r\n",
        6: b"GPS,1\nPHOTO 1616425418.8 18.6138 54.3709 44.8 10.0 1.0 0.5 1234.5\n",
        7: b"400825.1\n400825.3\n",
    }
    for k, data in samples.items():
        put("events", f"format{k}", bytes([k]) + data)
    put("exposures", "example", head(os.path.join(FIX, "example-project/exposures.csv"), 20))
    # MCAP files (small ones whole).
    for p in sorted(glob.glob(os.path.join(FIX, "mcap/**/*.mcap"), recursive=True)):
        data = open(p, "rb").read()
        if len(data) <= 64 << 10:
            put("mcap_container", os.path.basename(p), data)
            put("mcap_trajectory", os.path.basename(p), data)
    # Decoder seeds: schema + message of real files.
    for p, family in [
        ("mcap/rosbag2/cdr_test_0.mcap", "cdr"),
        ("mcap/husky/husky_cdr_zstd.mcap", "cdr"),
        ("mcap/novatel/novatel_ins1.mcap", "cdr"),
        ("mcap/husky/husky_foxglove_protobuf.mcap", "protobuf"),
        ("mcap/husky/husky_foxglove_json.mcap", "json"),
    ]:
        schemas, channels, messages = mcap_contents(os.path.join(FIX, p))
        seen = set()
        for cid, data in messages:
            sid = channels.get(cid)
            if sid is None or sid in seen or sid not in schemas:
                continue
            seen.add(sid)
            name, enc, sdata = schemas[sid]
            tag = f"{os.path.basename(p)}_{name.decode().replace('/', '_')}"
            if family == "cdr":
                put("cdr", tag, sdata + b"\0" + data)
            elif family == "protobuf":
                put("protobuf", tag, struct.pack("<H", min(len(sdata), 65535)) + sdata + data)
            else:
                put("json", tag, data)
    put("project", "example", open(os.path.join(FIX, "example-project/project.toml"), "rb").read())
    for k, t in enumerate(["images.csv", "image_points.csv", "points.csv", "exposures.csv"]):
        put("block_tables", t, bytes([k]) + head(os.path.join(FIX, "example-project", t), 30))
    put("qa_thresholds", "qa", open(os.path.join(FIX, "qa.toml"), "rb").read())
    # An outcome.json of the example block, made by the product.
    out = os.path.join(CORPUS, "_adjusted")
    subprocess.run(
        ["cargo", "run", "--release", "--quiet", "--", "adjust",
         os.path.join(FIX, "example-project/project.toml"), "-o", out, "--quiet"],
        cwd=ROOT, check=True,
    )
    put("outcome", "example", open(os.path.join(out, "outcome.json"), "rb").read())
    shutil.rmtree(out)
    # AT/SfM models and ground points.
    for rel, n in [("colmap/example-text/cameras.txt", 400), ("colmap/example-text/images.txt", 4000),
                   ("colmap/example-binary/cameras.bin", 4000), ("colmap/example-binary/images.bin", 4000),
                   ("bundler/Balbianello.out", 3000), ("opensfm/tracks.csv", 3000),
                   ("opensfm/ground_control_points.json", 4000)]:
        put("sfm_models", rel.replace("/", "_"), open(os.path.join(FIX, rel), "rb").read()[:n])
    put("sfm_models", "gcps.csv", b"Name;Easting;Northing;Elevation;sx;sy;sz\nG1;512568.7;5004069.8;100.0;0.02;0.02;0.03\n")
    put("sfm_models", "odm.txt", b"WGS84 UTM 32N\n512568.7 5004069.8 147.0 1000 2000 IMG_1.JPG G1\n")
    for t in sorted(os.listdir(CORPUS)):
        print(t, len(os.listdir(os.path.join(CORPUS, t))))


if __name__ == "__main__":
    main()
