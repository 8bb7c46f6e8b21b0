"""Checks one `cabwipe sim --json` summary (stdin) against issue 18's targets; argv: experiment, seed.
Prints one line; exits 1 if a target is missed."""
import json
import sys

m, seed = sys.argv[1], sys.argv[2]
v = json.load(sys.stdin)
p = v["paper"]
te, fz = v["tracking_error_mm"], v["force_z_n"]
al, cov = v["alignment_error_deg"]["mean"], v["coverage_pct"]
setpoint = -10.0 if m.startswith("baxter") else -4.0
checks = [
    ("mu_e", te["mean"] <= p["tracking_error_mean_mm"] / 2),
    ("s_fz", fz["std"] <= 0.7),
    ("mu_fz", abs(fz["mean"] - setpoint) <= 0.1),
    ("align", al <= 2.0),
    ("cov", cov >= 98.0),
    ("done", v["completed"]),
]
missed = [n for n, ok in checks if not ok]
ratio = te["mean"] / p["tracking_error_mean_mm"]
print(
    f"{m:24s} seed {seed}  mu_e {te['mean']:.2f} mm (x{ratio:.2f})  s_e {te['std']:.2f}  mu_fz {fz['mean']:.2f}  "
    f"s_fz {fz['std']:.2f} N  align {al:.2f} deg  cov {cov:.1f} %  "
    + ("targets met" if not missed else "MISSED " + ",".join(missed))
)
sys.exit(1 if missed else 0)
