#!/usr/bin/env python3
"""NTG against the IPOPT comparator, one table from Google Benchmark JSON files.

    taskset -c 1 build/bin/harrier_ntg_bench --benchmark_out=ntg1.json --benchmark_out_format=json
    taskset -c 1 build/bin/harrier_collocation_bench --benchmark_out=col1.json --benchmark_out_format=json
    (again as ntg2.json, col2.json: binaries alternated)
    bench/side_by_side.py --ntg ntg1.json ntg2.json --ipopt col1.json col2.json

Per case and run: NTG and IPOPT median / p99 (wall, us), the ratios IPOPT / NTG, and
the mean converged cost of each (minimum time: T).
"""
import argparse
import json
import sys

# NTG row -> IPOPT row, per case.
CASES = [("hover T=%s warm" % t, "BM_HoverMpc/T_ds:%d/warm:1/gn:1/check:0" % ds, "BM_CollocationHoverMpc/T_ds:%d/warm:1" % ds)
         for t, ds in (("1.5", 15), ("2", 20), ("3", 30), ("4", 40), ("6", 60))]
CASES += [("hover T=%s cold" % t, "BM_HoverMpc/T_ds:%d/warm:0/gn:1/check:0" % ds, "BM_CollocationHoverMpc/T_ds:%d/warm:0" % ds)
          for t, ds in (("1.5", 15), ("2", 20), ("3", 30), ("4", 40), ("6", 60))]
CASES += [("min-time cold", "BM_MinTime/warm:0", "BM_CollocationMinTime/warm:0"),
          ("min-time warm", "BM_MinTime/warm:1", "BM_CollocationMinTime/warm:1"),
          ("user problem cold", "BM_UserProblem/hints:0/warm:0", "BM_CollocationUserProblem/warm:0"),
          ("user problem warm", "BM_UserProblem/hints:0/warm:1", "BM_CollocationUserProblem/warm:1")]


def rows(path):
    out = {}
    for b in json.load(open(path))["benchmarks"]:
        name = b["name"].split("/iterations:")[0]
        out[name] = b
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ntg", nargs="+", required=True, help="harrier_ntg_bench JSON files, one per run")
    ap.add_argument("--ipopt", nargs="+", required=True, help="harrier_collocation_bench JSON files, same order")
    a = ap.parse_args()
    if len(a.ntg) != len(a.ipopt):
        sys.exit("side_by_side.py: --ntg and --ipopt need the same number of files")
    runs = [(rows(n), rows(i)) for n, i in zip(a.ntg, a.ipopt)]
    print("| case | run | NTG median / p99 [us] | IPOPT median / p99 [us] | median ratio | p99 ratio | NTG converged | NTG cost / IPOPT cost |")
    print("|---|---|---|---|---|---|---|---|")
    for label, ntg_name, ipopt_name in CASES:
        for k, (ntg, ipopt) in enumerate(runs, 1):
            n, i = ntg.get(ntg_name), ipopt.get(ipopt_name)
            if n is None or i is None:
                continue
            cost = ""
            if "cost_mean" in n and "cost_mean" in i:
                cost = "%.5g / %.5g" % (n["cost_mean"], i["cost_mean"])
            print("| %s | %d | %.0f / %.0f | %.0f / %.0f | %.1fx | %.1fx | %.3f | %s |" % (
                label, k, n["median_us"], n["p99_us"], i["median_us"], i["p99_us"],
                i["median_us"] / n["median_us"], i["p99_us"] / n["p99_us"], n["converged_frac"], cost))


if __name__ == "__main__":
    main()
