#!/usr/bin/env python3
"""Enforces Harrier's layering on the #include lines of every library and process source.

    check_layers.py ROOT              check the tree at ROOT; exit 1 on any violation
    check_layers.py --self-test ROOT  plant violations in a temporary copy of ROOT's sources
                                      and check that each one is reported (and nothing else)

A quoted or <harrier/...> include is resolved to a file (relative to the including file
first, then in the include/ folders, then by path suffix) and that file's layer must
be the includer's own layer or one it may use. Every include is also matched against the
external libraries below; a layer may only use the ones its row names.
"""

import fnmatch
import os
import re
import shutil
import subprocess
import sys
import tempfile

# External libraries the rules know, by include pattern (prefix, or a *glob for suffixes).
# Anything else (the standard library, POSIX, Eigen) is allowed everywhere.
EXTERNAL = {
    "dds": ("Fast DDS", ["fastdds/", "fastrtps/", "fastcdr/"]),
    "idl": ("generated DDS types", ["harrier/msg/"]),
    "protobuf": ("protobuf", ["google/protobuf/", "*.pb.h"]),
    "spdlog": ("spdlog", ["spdlog/"]),
    "cli11": ("CLI11", ["CLI/", "CLI11.hpp"]),
    "ceres": ("Ceres", ["ceres/"]),
    "zlib": ("zlib", ["zlib.h"]),
}
ALL_EXTERNAL = list(EXTERNAL)

# Never checked: tests and benchmarks may include anything.
EXEMPT = ["tests/*", "*/test/*", "bench/*", "services/record/fuzz/*", "services/fuzz/*"]

# name, label in messages, source globs (first matching row wins, so the narrow rows come
# first), harrier layers it may include (transitively: a layer may also include whatever
# those may), external libraries it may include.
LAYERS = [
    ("spline", "harrier::spline",
     ["model/include/harrier/model/bspline.hpp", "model/src/bspline.cpp",
      "model/include/harrier/model/spline_trajectory.hpp", "model/src/spline_trajectory.cpp"],
     [], []),
    ("model", "harrier::model", ["model/include/*", "model/src/*"], ["spline"], []),
    # Generic NTG: the spline basis only, no vehicle model.
    ("ntg", "harrier::ntg", ["planner/ntg/include/*", "planner/ntg/src/*"],
     ["spline"], ["ceres"]),
    # The ducted fan's problem family: NTG's terms, the vehicle model.
    ("fan_problem", "harrier::fan_problem",
     ["planner/fan_problem/include/*", "planner/fan_problem/src/*"], ["ntg", "model"], ["ceres"]),
    ("examples", "harrier::examples", ["planner/examples/include/*", "planner/examples/src/*"],
     ["fan_problem"], ["ceres"]),
    ("planner", "harrier::planner", ["planner/include/*", "planner/src/*"],
     ["fan_problem"], ["ceres"]),
    ("estimator", "harrier::estimator", ["estimator/include/*", "estimator/src/*"],
     ["model"], []),
    ("tracker", "harrier::tracker", ["tracker/include/*", "tracker/src/*"], ["model"], []),
    # The plant's hover hold runs its own EKF.
    ("io_bridge", "harrier::io_bridge", ["io_bridge/include/*", "io_bridge/src/*"],
     ["model", "estimator"], []),
    # The tools' JSON writer (header only, nlohmann-json): no protobuf, so that the tools
    # that link harrier::runtime only may use it.
    ("json", "harrier::json", ["services/config/include/harrier/config/json_file.hpp"], [], []),
    # The topic names alone (no DDS), for what a deployment expects to discover.
    ("topic_names", "harrier topic names", ["services/include/harrier/services/topics.hpp"],
     [], []),
    ("config", "harrier::config", ["services/config/include/*", "services/config/src/*"],
     ["model"], ["protobuf"]),
    # Schema -> EkfConfig, shared by the estimator process and the replay tool.
    ("estimator_config", "harrier::estimator_config", ["estimator/config/*"],
     ["config", "estimator"], ["protobuf"]),
    # The DDS-free process skeleton, linked by tools that publish nothing.
    ("runtime", "harrier::runtime",
     ["services/src/runtime.cpp", "services/src/latency.cpp",
      "services/include/harrier/services/runtime.hpp",
      "services/include/harrier/services/latency.hpp"],
     [], []),
    # The MCAP writer/reader has no DDS, so that its tests and the fuzzer link it alone.
    ("mcap", "harrier::mcap",
     ["services/record/src/mcap_*", "services/record/include/harrier/record/mcap.hpp"],
     [], ["zlib"]),
    ("record", "harrier::record", ["services/record/src/*", "services/record/include/*"],
     ["services", "mcap"], ["dds", "idl", "spdlog"]),
    # node.cpp parses the command line, hence CLI11 (linked PRIVATE).
    ("services", "harrier::services", ["services/src/*", "services/include/*"],
     ["runtime", "config", "model", "topic_names"], ["dds", "idl", "spdlog", "cli11"]),
    ("tools_common", "tools/common", ["tools/common/*"], ["runtime"], []),
    # Launch descriptions and deployments as data: bases resolved, configurations, drift,
    # host files. No DDS, so that the campaigns and the deployment tools use them.
    ("launch_model", "harrier launch descriptions",
     ["tools/launch/launch_description.*", "tools/launch/deployment.*"],
     ["config", "topic_names"], ["protobuf"]),
    # The launcher's supervision (harrier_supervisor): its children's start and stop order, a
    # host's part of a deployment, the bring-up. It may use the launcher's own files
    # (children, clock probe) and the DDS runtime, never a component's algorithms.
    ("supervisor", "the launcher's supervision",
     ["tools/launch/launch_children.*", "tools/launch/host_supervisor.*", "tools/launch/bring_up.*"],
     ["launch_model", "services", "config", "json", "runtime", "tools_common"],
     ["protobuf", "spdlog", "dds", "idl"]),
    # The traces' analysis behind every campaign figure: plain C++ (the model's angles), no
    # DDS, no protobuf.
    ("analysis", "harrier::trace_analysis", ["tools/analysis/include/*", "tools/analysis/src/*"],
     ["model"], []),
    # Processes: each app/ folder and each tools/<name>/ is its own process; none may
    # include another's files. The DDS-free tools are built with HARRIER_BUILD_DDS=OFF or
    # link harrier::runtime only, so they must not reach for DDS.
    ("tool_ntg_solve", "process", ["tools/ntg_solve/*"],
     ["planner", "examples", "config", "json", "tools_common"], ["protobuf", "cli11", "ceres"]),
    # The campaigns write overlays of the deployed stack as protobuf messages.
    ("tool_campaign", "process", ["tools/campaigns/harrier_failover.cpp",
                                  "tools/campaigns/harrier_experiment.cpp"],
     ["runtime", "json", "tools_common", "analysis", "config", "launch_model"],
     ["cli11", "protobuf"]),
    ("tool_runtime_only", "process", ["tools/campaigns/*", "tools/jitter/*"],
     ["runtime", "json", "tools_common"], ["cli11"]),
    ("tool", "process", ["tools/*"], ["*libraries*", "tools_common"], ALL_EXTERNAL),
    ("app", "process", ["*/app/*"], ["*libraries*"], ALL_EXTERNAL),
]
PROCESS_LAYERS = {"tool_ntg_solve", "tool_campaign", "tool_runtime_only", "tool", "app"}
LIBRARY_LAYERS = [row[0] for row in LAYERS
                  if row[0] not in PROCESS_LAYERS and row[0] != "tools_common"]

SOURCE_EXT = (".cpp", ".cc", ".cxx", ".c", ".hpp", ".hh", ".hxx", ".h", ".ipp", ".inl", ".tpp")
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')
STRING_RE = re.compile(r'"(?:\\.|[^"\\])*"')
BLOCK_COMMENT_RE = re.compile(r"/\*.*?\*/")
LINE_COMMENT_RE = re.compile(r"//.*")


def _closure():
    direct = {}
    for name, _, _, uses, _ in LAYERS:
        expanded = []
        for u in uses:
            expanded += LIBRARY_LAYERS if u == "*libraries*" else [u]
        direct[name] = expanded
    closed = {}
    for name in direct:
        seen, todo = set(), list(direct[name])
        while todo:
            u = todo.pop()
            if u not in seen:
                seen.add(u)
                todo += direct[u]
        closed[name] = seen
    return closed


MAY_USE = _closure()
LABEL = {row[0]: row[1] for row in LAYERS}
EXTERNALS_OK = {row[0]: set(row[4]) for row in LAYERS}


def is_build_dir(path, name):
    # Build trees (build/, build-*/, cmake-build-*/ or any CMake binary dir) hold copies and
    # generated code that are not the project's sources.
    return (name.startswith(".") or name == "node_modules"
            or re.match(r"(cmake-)?build([-_.].*)?$", name)
            or os.path.exists(os.path.join(path, "CMakeCache.txt")))


def list_sources(root):
    out = []
    for d, dirs, files in os.walk(root):
        dirs[:] = sorted(x for x in dirs if not is_build_dir(os.path.join(d, x), x))
        for f in sorted(files):
            if f.endswith(SOURCE_EXT):
                out.append(os.path.relpath(os.path.join(d, f), root).replace(os.sep, "/"))
    return out


def layer_of(rel):
    """Layer name of a project path, "exempt", or None when no row covers it."""
    if any(fnmatch.fnmatch(rel, g) for g in EXEMPT):
        return "exempt"
    for name, _, globs, _, _ in LAYERS:
        if any(fnmatch.fnmatch(rel, g) for g in globs):
            return name
    return None


def process_of(rel):
    """The folder that owns a process's files: .../app or tools/<name>."""
    parts = rel.split("/")
    if "app" in parts[:-1]:
        return "/".join(parts[:parts.index("app") + 1])
    if parts[0] == "tools" and len(parts) > 2:
        return "/".join(parts[:2])
    return None


def externals_of(inc):
    hits = []
    for key, (_, patterns) in EXTERNAL.items():
        for p in patterns:
            if fnmatch.fnmatch(inc, p) if p.startswith("*") else inc.startswith(p):
                hits.append(key)
                break
    return hits


class Tree:
    def __init__(self, root):
        self.sources = list_sources(root)
        self.files = set(self.sources)
        self.include_roots = sorted({s[:s.index("/include/") + len("/include")]
                                     for s in self.sources if "/include/" in s})

    def resolve(self, includer, inc, quoted):
        """Candidate project paths an include may name (real files, else where it would be)."""
        if quoted:
            rel = os.path.normpath(os.path.join(os.path.dirname(includer), inc))
            rel = rel.replace(os.sep, "/")
            if rel in self.files:
                return [rel]
        hits = [r + "/" + inc for r in self.include_roots if r + "/" + inc in self.files]
        if hits:
            return hits
        if quoted:
            hits = [s for s in self.sources if s.endswith("/" + inc)]
            if hits:
                return hits
        # Generated headers (harrier/record/idl_texts.hpp): the folder of harrier/<c>/ decides.
        m = re.match(r"harrier/[^/]+/", inc)
        if m:
            return [r + "/" + inc for r in self.include_roots
                    if any(s.startswith(r + "/" + m.group(0)) for s in self.sources)]
        return []


def describe(layer, path):
    if layer == "exempt":
        return "test or benchmark code (%s)" % path
    if layer in PROCESS_LAYERS:
        return "the process %s (%s)" % (process_of(path), path)
    if layer == "tools_common":
        return "tools/ (%s)" % path
    return "%s (%s)" % (LABEL[layer], path)


def who(layer, rel):
    return "process " + process_of(rel) if layer in PROCESS_LAYERS else LABEL[layer]


def check_include(tree, rel, layer, inc, quoted):
    """None when allowed, else what the includer may not depend on."""
    found = externals_of(inc)
    for key in found:
        if key not in EXTERNALS_OK[layer]:
            return EXTERNAL[key][0]
    if found or not (quoted or inc.startswith("harrier/")):
        return None
    problems = []
    for target in tree.resolve(rel, inc, quoted):
        t = layer_of(target)
        if t is None:
            continue  # reported where that file is scanned
        if t in PROCESS_LAYERS:
            # A process's files are its own: one app never includes another's.
            if process_of(target) == process_of(rel):
                return None
        elif t == layer or t in MAY_USE[layer]:
            return None
        problems.append(describe(t, target))
    # Several candidates: the compiler may pick any, so one allowed one is enough.
    return problems[0] if problems else None


def read_includes(path):
    """(line number, include, quoted) of each #include outside block comments."""
    out, in_comment = [], False
    with open(path, encoding="utf-8", errors="replace") as f:
        for n, line in enumerate(f, 1):
            if in_comment:
                if "*/" not in line:
                    continue
                line, in_comment = line.split("*/", 1)[1], False
            m = INCLUDE_RE.match(line)
            if m:
                out.append((n, m.group(2).strip(), m.group(1) == '"'))
            if "/*" in line:
                # Strings first, so that a "/*" inside a literal (a glob) opens no comment.
                code = STRING_RE.sub('""', line)
                code = LINE_COMMENT_RE.sub("", BLOCK_COMMENT_RE.sub("", code))
                in_comment = "/*" in code
    return out


def check(root):
    """Violation messages for the tree at root, and the number of files checked."""
    tree, violations, checked = Tree(root), [], 0
    for rel in tree.sources:
        layer = layer_of(rel)
        if layer == "exempt":
            continue
        if layer is None:
            violations.append("%s:1: is in no layer of tests/deps/check_layers.py; add it to "
                              "LAYERS (or EXEMPT) so its includes are checked" % rel)
            continue
        checked += 1
        for n, inc, quoted in read_includes(os.path.join(root, rel)):
            bad = check_include(tree, rel, layer, inc, quoted)
            if bad:
                violations.append('%s:%d: includes "%s": %s may not depend on %s'
                                  % (rel, n, inc, who(layer, rel), bad))
    return violations, checked


# Planted faults: (file, line to append, text the report must contain). Files that the tree
# no longer has are created, since the layer is decided by the path alone.
PLANTS = [
    ("tracker/src/controller.cpp", '#include "harrier/planner/hover_mpc.hpp"',
     "harrier::tracker may not depend on harrier::planner"),
    ("model/src/lqr.cpp", "#include <fastdds/dds/domain/DomainParticipant.hpp>",
     "harrier::model may not depend on Fast DDS"),
    ("planner/ntg/src/sqp.cpp", '#include "harrier/model/ducted_fan.hpp"',
     "harrier::ntg may not depend on harrier::model"),
    ("planner/ntg/src/evaluator.hpp",
     '#include "../../examples/include/harrier/examples/pvtol_flat.hpp"',
     "harrier::ntg may not depend on harrier::examples"),
    ("planner/src/hover_mpc.cpp", '#include "harrier/examples/van_der_pol.hpp"',
     "harrier::planner may not depend on harrier::examples"),
    ("estimator/src/ekf.cpp", "#include <ceres/jet.h>",
     "harrier::estimator may not depend on Ceres"),
    ("model/src/pvtol.cpp", '#include "pvtol_config.pb.h"',
     "harrier::model may not depend on protobuf"),
    ("io_bridge/src/simulator.cpp", "#include <spdlog/spdlog.h>",
     "harrier::io_bridge may not depend on spdlog"),
    ("tracker/src/mode_manager.cpp", "#include <CLI/CLI.hpp>",
     "harrier::tracker may not depend on CLI11"),
    ("estimator/include/harrier/estimator/ekf.hpp", '#include "harrier/config/config.hpp"',
     "harrier::estimator may not depend on harrier::config"),
    ("services/config/src/config.cpp", '#include "harrier/msg/state.h"',
     "harrier::config may not depend on generated DDS types"),
    ("services/config/src/model_config.cpp", "#include <spdlog/spdlog.h>",
     "harrier::config may not depend on spdlog"),
    ("services/src/runtime.cpp", '#include "harrier/services/dds.hpp"',
     "harrier::runtime may not depend on harrier::services"),
    ("services/record/src/mcap_writer.cpp", "#include <fastcdr/Cdr.h>",
     "harrier::mcap may not depend on Fast DDS"),
    ("services/src/node.cpp", '#include "harrier/tracker/controller.hpp"',
     "harrier::services may not depend on harrier::tracker"),
    ("tracker/app/tracker_main.cpp", '#include "../../planner/app/planner_params.hpp"',
     "process tracker/app may not depend on the process planner/app"),
    ("io_bridge/src/plant_loop.cpp", '#include "tool_util.hpp"',
     "harrier::io_bridge may not depend on tools/ (tools/common/tool_util.hpp)"),
    ("model/src/ducted_fan.cpp", '#include "../../tools/ntg_solve/ntg_solve.cpp"',
     "harrier::model may not depend on the process tools/ntg_solve"),
    ("tools/jitter/harrier_jitter.cpp", '#include "harrier/services/dds.hpp"',
     "process tools/jitter may not depend on harrier::services"),
    ("tools/launch/host_supervisor.cpp", '#include "harrier/tracker/controller.hpp"',
     "the launcher's supervision may not depend on harrier::tracker"),
    # A multi-line comment, and a "/*" inside a string, hide no include that follows them.
    ("services/src/latency.cpp",
     '/* a comment\n   over lines */ const char* glob = "rt/*";\n#include <spdlog/spdlog.h>',
     "harrier::runtime may not depend on spdlog"),
    ("mission/src/mission.cpp", "#include <vector>", "is in no layer"),
]
# Allowed includes that must stay silent: relative, own-layer, suffix-resolved, generated.
CLEAN_PLANTS = [
    ("planner/ntg/src/solver.cpp", '#include "../include/harrier/ntg/ocp.hpp"'),
    ("planner/ntg/src/ocp.cpp", '#include "harrier/model/spline_trajectory.hpp"'),
    ("tools/campaigns/harrier_failover.cpp", '#include "tool_util.hpp"'),
    ("tools/ntg_solve/ntg_solve.cpp", '#include "../common/tool_util.hpp"'),
    ("services/record/src/catalog.cpp", '#include "harrier/record/idl_texts.hpp"'),
    ("estimator/config/include/harrier/estimator/ekf_config_from_proto.hpp",
     "#include <google/protobuf/message.h>"),
    ("planner/app/planner_main.cpp", '#include "harrier/estimator/ekf.hpp"'),
    ("model/src/lqr.cpp", "/* #include <fastdds/dds/core/Entity.hpp> */"),
    ("model/src/lqr.cpp", "/*\n#include <fastdds/dds/core/Entity.hpp>\n*/"),
]


def self_test(root):
    tmp = tempfile.mkdtemp(prefix="harrier_deps_")
    failures = []
    try:
        for rel in list_sources(root):
            os.makedirs(os.path.join(tmp, os.path.dirname(rel)), exist_ok=True)
            shutil.copyfile(os.path.join(root, rel), os.path.join(tmp, rel))
        os.makedirs(os.path.join(tmp, "planner/app"), exist_ok=True)
        with open(os.path.join(tmp, "planner/app/planner_params.hpp"), "w") as f:
            f.write("#pragma once\n")
        baseline = set(check(tmp)[0])

        def plant(rel, line):
            path = os.path.join(tmp, rel)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            old = open(path).read() if os.path.exists(path) else None
            text = (old or "")
            text += ("" if text.endswith("\n") or not text else "\n") + line + "\n"
            with open(path, "w") as f:
                f.write(text)
            return old, text.count("\n")

        def unplant(rel, old):
            path = os.path.join(tmp, rel)
            if old is None:
                os.remove(path)
            else:
                with open(path, "w") as f:
                    f.write(old)

        for rel, line, expected in PLANTS:
            old, n = plant(rel, line)
            new = sorted(set(check(tmp)[0]) - baseline)
            unplant(rel, old)
            want = "%s:%d: " % (rel, 1 if expected == "is in no layer" else n)
            ok = len(new) == 1 and new[0].startswith(want) and expected in new[0]
            print("%s planted %-45s -> %s" % ("ok  " if ok else "FAIL", rel,
                                              " | ".join(new) if new else "not reported"))
            if not ok:
                failures.append((rel, line, expected, new))
        for rel, line in CLEAN_PLANTS:
            old, _ = plant(rel, line)
            new = sorted(set(check(tmp)[0]) - baseline)
            unplant(rel, old)
            print("%s allowed %-45s %s" % ("ok  " if not new else "FAIL", rel,
                                          line.replace("\n", "\\n")))
            if new:
                failures.append((rel, line, "nothing", new))

        # End to end: the command ctest runs exits non-zero and prints the message.
        rel, line, expected = PLANTS[0]
        old, _ = plant(rel, line)
        run = subprocess.run([sys.executable, os.path.abspath(__file__), tmp],
                             capture_output=True, text=True)
        unplant(rel, old)
        ok = run.returncode == 1 and expected in run.stdout
        print("%s exit code %d on a planted fault" % ("ok  " if ok else "FAIL", run.returncode))
        if not ok:
            failures.append((rel, line, "exit 1", [run.stdout + run.stderr]))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    for rel, line, expected, got in failures:
        print("self-test failure: %s + %s: expected %r, got %r" % (rel, line, expected, got))
    print("dependency_rules self-test: %d planted faults, %d allowed includes, %d failures"
          % (len(PLANTS), len(CLEAN_PLANTS), len(failures)))
    return 1 if failures else 0


def main(argv):
    args = [a for a in argv if a != "--self-test"]
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    root = os.path.abspath(args[0])
    if "--self-test" in argv:
        return self_test(root)
    violations, checked = check(root)
    for v in violations:
        print(v)
    print("dependency_rules: %d files checked, %d violations" % (checked, len(violations)))
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
