#!/usr/bin/env bash
# Builds the FirstOrder example cdylib, checks its exported symbols, zips it into an .fmu under
# a temporary directory and runs the fmpy-side checks of fmu_roundtrip.py on it (XSD validation,
# `fmpy validate`, `fmpy simulate`, FMU2Slave calls). Nothing is written into the work tree.
#
#   crates/fmi2-export/tests/fmu_roundtrip.sh            # from anywhere in the checkout
#   KEEP_OUT=1 crates/fmi2-export/tests/fmu_roundtrip.sh  # keep the temporary directory
#
# Needs the project's .venv (fmpy, lxml) and `nm` (binutils).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
python="$root/.venv/bin/python"
target="${CARGO_TARGET_DIR:-$root/target}"

cargo build --quiet -p fmi2-export --example first_order --manifest-path "$root/Cargo.toml"
library="$target/debug/examples/libfirst_order.so"

# Exactly the 34 FMI 2.0 CS functions are exported, nothing else.
expected="$(sed -n '/^pub const EXPORTED_FUNCTIONS/,/^];/p' "$here/../src/lib.rs" | grep -o '"fmi2[A-Za-z]*"' | tr -d '"' | sort)"
actual="$(nm -D --defined-only "$library" | awk '{print $3}' | sort)"
if [ "$expected" != "$actual" ]; then
  echo "FAILED exported symbols differ from the 34 FMI 2.0 functions:"
  diff <(echo "$expected") <(echo "$actual") || true
  echo "0 passed, 1 failed"
  exit 1
fi
echo "ok     $(echo "$actual" | wc -l) exported symbols, exactly the FMI 2.0 CS set"

out="$(mktemp -d /tmp/fmi2-export-fmu.XXXXXX)"
[ "${KEEP_OUT:-0}" = 1 ] || trap 'rm -rf "$out"' EXIT
"$python" "$here/fmu_roundtrip.py" "$library" "$here/data/FirstOrder.xml" "$here/data/FirstOrder.html" "$out"
"$root/.venv/bin/fmpy" validate "$out/FirstOrder.fmu"
"$root/.venv/bin/fmpy" simulate "$out/FirstOrder.fmu" --output-file "$out/result.csv" >/dev/null
echo "ok     fmpy CLI: validate and simulate ($(wc -l < "$out/result.csv") result lines)"
if [ "${KEEP_OUT:-0}" = 1 ]; then echo "kept $out"; fi
