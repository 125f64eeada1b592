"""Share of Embree's samples in a ``perf record`` profile at VEX-encoded (AVX/AVX2) vector
instructions against legacy SSE ones, classified by disassembling each sampled address.

    python isa_share.py PERF_DATA LIBEMBREE_SO
"""
import re
import subprocess
import sys

data, so = sys.argv[1], sys.argv[2]
report = subprocess.run(["perf", "report", "-i", data, "--no-children", "--sort", "sym",
                         "--dsos", so.rsplit("/", 1)[-1], "-F", "overhead,sym"],
                        capture_output=True, text=True).stdout
samples = [(float(m.group(1)), int(m.group(2), 16))
           for m in re.finditer(r"^\s+([\d.]+)%\s+\[\.\]\s+0x([0-9a-f]+)", report, re.M)]
share = {"vex": 0.0, "sse": 0.0, "other": 0.0}
for pct, address in samples:
    out = subprocess.run(["objdump", "-d", f"--start-address={address}",
                          f"--stop-address={address + 16}", so],
                         capture_output=True, text=True).stdout
    line = next((l for l in out.splitlines() if re.match(rf"\s*{address:x}:", l)), "")
    mnemonic = line.split("\t")[2].split()[0] if line.count("\t") >= 2 else ""
    operands = line.split("\t")[2] if line.count("\t") >= 2 else ""
    if mnemonic.startswith("v") and ("mm" in operands):
        share["vex"] += pct
    elif "xmm" in operands:
        share["sse"] += pct
    else:
        share["other"] += pct
total = sum(share.values())
print(f"{data}: {len(samples)} addresses, {total:.1f}% of all samples in Embree; of those at "
      f"vector instructions: VEX {share['vex']:.1f}%, legacy SSE {share['sse']:.1f}% "
      f"(scalar/integer: {share['other']:.1f}%)")
