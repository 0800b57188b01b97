"""Re-run the hostile inputs of docs/hostile-inputs.md; print JSON [{case, argv, rc, stderr, lines, seconds}]
for the quadsim on PYTHONPATH. Usage: ``python scripts/hostile_inputs.py WORKDIR [CASE,CASE...]`` (the cases
to skip); mounts a 64 KiB tmpfs (root) for the full-disk case."""
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import time

W = sys.argv[1]  # work dir
SKIP = set(sys.argv[2].split(",")) if len(sys.argv) > 2 else set()
shutil.rmtree(W, ignore_errors=True)
os.makedirs(W)
os.chdir(W)
PY = [sys.executable, "-m", "quadsim.cli"]
SHORT = '[base]\n"platform.path" = "static"\n"platform.start_m" = [3.0, 2.0, 1.0]\n"sim.t_max_s" = 0.3\n'
open("spec.toml", "w").write("seeds = 2\n" + SHORT + '[grid]\n"guidance.law" = ["bpg", "pn"]\n')
subprocess.run(PY + ["sweep", "spec.toml", "--store", "runs.sqlite"], capture_output=True)
os.makedirs("adir")
open("afile", "w").write("x")
cols = "t,x,y,z,vx,vy,vz,phi,theta,psi,xT,yT,zT,omega1,omega2,omega3,omega4"
open("hdr.csv", "w").write(cols + "\n")
open("nan.csv", "w").write(cols + "\n" + ",".join(["0.0"] * 17) + "\n" + "0.1,nan" + ",0.0" * 15 + "\n")
open("rev.csv", "w").write(cols + "\n" + "0.2" + ",0.0" * 16 + "\n" + "0.1" + ",0.0" * 16 + "\n")
open("seed.toml", "w").write(SHORT + '[grid]\n"sim.seed" = [5, 9223372036854775808]\n')
open("tmax.toml", "w").write('[grid]\n"sim.t_max_s" = [1.0, 1e9]\n')
open("dt.toml", "w").write('[grid]\n"sim.control_dt_s" = [0.003]\n"sim.dt_s" = [0.001, 0.003]\n')
open("dtbad.toml", "w").write('[grid]\n"sim.control_dt_s" = [0.003, 0.002]\n"sim.dt_s" = [0.001, 0.003]\n')
open("dup.toml", "w").write('"quad.jz" = 0.4\n[quad]\njz = 0.5\n')
open("big.toml", "w").write("seeds = 1000\n[grid]\n" + f'"platform.speed_kmh" = {list(range(100))}\n'
                            + f'"guidance.pn_gain" = {[1 + i for i in range(300)]}\n')
c = sqlite3.connect("foreign.sqlite")
c.execute("CREATE TABLE notes (id INTEGER, text TEXT)")
c.commit()
c.close()
shutil.copy("runs.sqlite", "bad.sqlite")
c = sqlite3.connect("bad.sqlite")
rid = c.execute("SELECT run_id FROM runs ORDER BY spec_index LIMIT 1").fetchone()[0]
c.execute("UPDATE runs SET config_json = '{\"quad.mass_kg\": 2.0,', grid_json = '[' WHERE run_id = ?",
          (rid,))
c.commit()
c.close()
os.makedirs("fs")
mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", "fs"]).returncode == 0
if mounted:
    open("fs/old.csv", "w").write("old,csv\n")
    with open("fs/filler", "wb", buffering=0) as f:
        try:
            while True:
                f.write(b"\0" * 1024)
        except OSError:
            pass
CASES = [
    ("1", "export onto its own store", ["export", "runs.sqlite", "-o", "runs.sqlite"]),
    ("3", "export on a full disk (64 KiB tmpfs, old CSV there)", ["export", "runs.sqlite", "-o", "fs/old.csv"]),
    ("4", "run with seed 2^63", ["run", "--set", "sim.seed=9223372036854775808"]),
    ("4", "sweep grid sim.seed = [5, 2^63]", ["sweep", "seed.toml", "--store", "seed.sqlite"]),
    ("5", "run t_max_s = 1e9", ["run", "--set", "sim.t_max_s=1e9"]),
    ("5", "run t_max_s = 1e5", ["run", "--set", "sim.t_max_s=1e5"]),
    ("5", "run t_max_s = 1e4 with --trajectory", ["run", "--set", "sim.t_max_s=1e4", "--trajectory", "t.csv"]),
    ("5", "sweep grid t_max_s = [1, 1e9]", ["sweep", "tmax.toml", "--store", "tmax.sqlite"]),
    ("5", "--dry-run of 3e7 runs", ["sweep", "big.toml", "--store", "big.sqlite", "--dry-run"]),
    ("5", "sweep of 3e7 runs", ["sweep", "big.toml", "--store", "big.sqlite"]),
    ("7", "--trajectory DIR", ["run", "--trajectory", "adir"]),
    ("7", "export -o DIR", ["export", "runs.sqlite", "-o", "adir"]),
    ("7", "table2 --plot FILE", ["table2", "--plot", "afile"]),
    ("7", "--config DIR", ["run", "--config", "adir"]),
    ("7", "--config /dev/zero", ["run", "--config", "/dev/zero"]),
    ("7", "spec /dev/zero", ["sweep", "/dev/zero", "--store", "z.sqlite"]),
    ("7", "spec DIR", ["sweep", "adir", "--store", "z.sqlite"]),
    ("7", "--from header-only CSV", ["plot", "-o", "p", "--from", "hdr.csv"]),
    ("7", "--from CSV with NaN", ["plot", "-o", "p", "--from", "nan.csv"]),
    ("7", "--from CSV with reversed time", ["plot", "-o", "p", "--from", "rev.csv"]),
    ("7", "--from /dev/zero", ["plot", "-o", "p", "--from", "/dev/zero"]),
    ("7", "--set quad.jz=0.01", ["run", "--set", "quad.jz=0.01"]),
    ("7", "--set quad.jz=0.7 (triangle inequality)", ["run", "--set", "quad.jz=0.7"]),
    ("7", "tampered store row: export", ["export", "bad.sqlite", "-o", "bad.csv"]),
    ("7", "tampered store row: run --from-store", ["run", "--from-store", "bad.sqlite", rid]),
    ("8", "grid control_dt [0.003] x dt [0.001, 0.003] (--dry-run)",
     ["sweep", "dt.toml", "--store", "dt.sqlite", "--dry-run"]),
    ("8", "grid control_dt [0.003, 0.002] x dt [0.001, 0.003]", ["sweep", "dtbad.toml", "--store", "dtbad.sqlite"]),
    ("9", "sweep into a foreign SQLite file", ["sweep", "spec.toml", "--store", "foreign.sqlite"]),
    ("12", "dotted and table key for one setting", ["run", "--config", "dup.toml"]),
    ("12", "table2 --set platform.speed_kmh=5", ["table2", "--set", "platform.speed_kmh=5"]),
]
out = []
for n, what, argv in CASES:
    if what in SKIP or (n == "3" and not mounted):
        out.append({"defect": n, "case": what, "argv": argv, "rc": None, "stderr": "(not re-run)", "seconds": None})
        continue
    t = time.perf_counter()
    try:
        p = subprocess.run(PY + argv, capture_output=True, text=True, timeout=30)
        rc, err = p.returncode, p.stderr.strip().splitlines()
    except subprocess.TimeoutExpired:
        rc, err = "timeout", ["(no exit in 30 s)"]
    lines = len(err)
    out.append({"defect": n, "case": what, "argv": argv, "rc": rc, "stderr": err[-1] if err else "", "lines": lines,
                "seconds": round(time.perf_counter() - t, 2)})
out.append({"left": sorted(os.listdir(".")), "fs": sorted(os.listdir("fs")) if mounted else None,
            "store_bytes": os.path.getsize("runs.sqlite"), "foreign": os.path.getsize("foreign.sqlite")})
if mounted:
    subprocess.run(["umount", "-l", "fs"])
print(json.dumps(out, indent=1))
