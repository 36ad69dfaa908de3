#!/usr/bin/env bash
# The minimum supported Rust version (`rust-version` in Cargo.toml) is a real lower bound:
#  1. every crate the library and the binary build with (normal and build dependencies, as
#     locked) declares a rust-version no newer than ours;
#  2. our own code uses no standard-library API newer than ours: clippy's `incompatible_msrv`
#     reads rust-version and is denied in Cargo.toml's [lints], so the clippy step of .ci/run
#     enforces it;
#  3. where a toolchain of exactly that version is installed, the crate is built with it.
# Dev-dependencies (tests only) may need a newer toolchain; they are listed, not checked.
set -euo pipefail
cd "$(dirname "$0")/.."
msrv=$(sed -n 's/^rust-version *= *"\([0-9.]*\)"/\1/p' Cargo.toml)
[ -n "$msrv" ] || { echo "msrv: Cargo.toml has no rust-version" >&2; exit 1; }
host=$(rustc -vV | sed -n 's/^host: //p')
mkdir -p target
cargo metadata --locked --format-version 1 --filter-platform "$host" >target/msrv-metadata.json
python3 - "$msrv" target/msrv-metadata.json <<'PY'
import json, sys
msrv, path = sys.argv[1], sys.argv[2]
def key(v):
    return tuple(int(x) for x in v.split(".")) + (0,) * (3 - len(v.split(".")))
meta = json.load(open(path))
pkgs = {p["id"]: p for p in meta["packages"]}
nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
root = next(i for i, p in pkgs.items() if p["name"] == "railvib" and i in nodes)
def closure(kinds):
    seen, stack = set(), [root]
    while stack:
        i = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        for d in nodes[i]["deps"]:
            if i != root or any(k["kind"] in kinds for k in d["dep_kinds"]):
                stack.append(d["pkg"])
    return seen - {root}
build = closure({None, "build"})
newer = sorted((pkgs[i]["name"], pkgs[i]["version"], pkgs[i]["rust_version"])
               for i in build if pkgs[i].get("rust_version") and key(pkgs[i]["rust_version"]) > key(msrv))
dev_only = closure({None, "build", "dev"}) - build
dev_newer = sorted((pkgs[i]["name"], pkgs[i]["rust_version"])
                   for i in dev_only if pkgs[i].get("rust_version") and key(pkgs[i]["rust_version"]) > key(msrv))
if newer:
    for n, v, r in newer:
        print(f"msrv: {n} {v} needs Rust {r}, newer than railvib's rust-version {msrv}", file=sys.stderr)
    sys.exit(1)
top = max((pkgs[i].get("rust_version") or "0" for i in build), key=key)
print(f"msrv: {len(build)} build dependencies, the newest declared rust-version is {top} (railvib: {msrv})")
if dev_newer:
    print("msrv: test-only dependencies that need a newer toolchain: "
          + ", ".join(f"{n} ({r})" for n, r in dev_newer))
PY
grep -q '^incompatible_msrv *= *"deny"' Cargo.toml || { echo "msrv: Cargo.toml must deny clippy::incompatible_msrv" >&2; exit 1; }
if rustup toolchain list 2>/dev/null | grep -q "^$msrv"; then
    cargo +"$msrv" build --locked --release --lib --bins
    echo "msrv: built with Rust $msrv"
else
    echo "msrv: no Rust $msrv toolchain installed here (rustup cannot fetch one on this machine);" \
         "checked by the declared versions above and by clippy::incompatible_msrv"
fi
