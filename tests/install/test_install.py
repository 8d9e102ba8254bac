#!/usr/bin/python3
"""Installation test: `cmake --install` of the build tree into a scratch prefix, then the
installed files, the installed `ddem --version`, and the consumer project tests/install/consumer
built and run against the prefix twice: through find_package(ddem CONFIG) (CMAKE_PREFIX_PATH)
and through pkg-config (PKG_CONFIG_PATH). Steps depend on each other: the first failure ends
the test with exit status 1.

usage: test_install.py --build DIR --source DIR --work DIR --mpiexec PATH --cmake PATH
                       --pkg-config PATH --cxx PATH --c PATH --libdir DIR --build-type TYPE
                       --version X.Y.Z
"""
import argparse
import os
import re
import shlex
import shutil
import subprocess
import sys
import time

ARGS = None

# What the consumer prints when every check in it ran.
CONSUMER_LINES = [
    "consumer: dot 32.0 cross_z -3.0",
    "consumer: critical damping 447.214",
    "consumer: delaunay ",
    "consumer: scenario 'install consumer', 36 particles, 5 steps",
    "consumer: input error caught",
    "consumer: ok",
]


def fail(message):
    print(f"install_consumer: FAILED: {message}", flush=True)
    sys.exit(1)


def run(step, cmd, env=None, cwd=None, timeout=300):
    """Runs cmd; fails the test with its output unless it exits 0. Returns stdout."""
    t0 = time.time()
    print(f"install_consumer: {step}: {' '.join(shlex.quote(c) for c in cmd)}", flush=True)
    env = dict(os.environ if env is None else env, OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout)
    if p.returncode != 0:
        fail(f"{step}: exit status {p.returncode}\n--- stdout\n{p.stdout}\n--- stderr\n{p.stderr}")
    print(f"install_consumer: {step}: ok ({time.time() - t0:.1f} s)", flush=True)
    return p.stdout


def check_consumer_output(how, out):
    for line in CONSUMER_LINES:
        if line not in out:
            fail(f"consumer ({how}) did not print '{line}':\n{out}")
    if f"consumer: ddem {ARGS.version} (git {ARGS.git_describe})" not in out:
        fail(f"consumer ({how}) printed no version line for ddem {ARGS.version}:\n{out}")


def installed_files(prefix):
    lib = os.path.join(prefix, ARGS.libdir)
    expected = [
        "bin/ddem", "bin/ddem_bench",
        f"{ARGS.libdir}/libddem_core.a",
        "include/ddem/version.hpp", "include/ddem/core/vec3.hpp",
        "include/ddem/laws/contact_laws.hpp", "include/ddem/solver/simulation.hpp",
        f"{ARGS.libdir}/cmake/ddem/ddemConfig.cmake",
        f"{ARGS.libdir}/cmake/ddem/ddemConfigVersion.cmake",
        f"{ARGS.libdir}/cmake/ddem/ddemTargets.cmake",
        f"{ARGS.libdir}/cmake/ddem/modules/FindMETIS.cmake",
        f"{ARGS.libdir}/cmake/ddem/modules/FindQhull.cmake",
        f"{ARGS.libdir}/cmake/ddem/modules/FindPETSc.cmake",
        f"{ARGS.libdir}/pkgconfig/ddem.pc",
    ]
    missing = [f for f in expected if not os.path.isfile(os.path.join(prefix, f))]
    if missing:
        fail(f"not installed: {', '.join(missing)}")
    # Every public header of the source tree is installed.
    src = os.path.join(ARGS.source, "include")
    for root, _, files in os.walk(src):
        for f in files:
            rel = os.path.relpath(os.path.join(root, f), src)
            if f.endswith(".hpp") and not os.path.isfile(os.path.join(prefix, "include", rel)):
                fail(f"public header include/{rel} not installed")
    # Nothing of the tests.
    if any(n.startswith(("test_", "mpitest_")) for n in os.listdir(os.path.join(prefix, "bin"))):
        fail("test programs installed")
    print(f"install_consumer: installed files: ok", flush=True)
    return lib


def check_version_header(prefix):
    text = open(os.path.join(prefix, "include/ddem/version.hpp")).read()
    for name in ("DDEM_VERSION", "DDEM_GIT_DESCRIBE", "DDEM_COMPILER", "DDEM_BUILD_TYPE",
                 "DDEM_CXX_FLAGS"):
        if not re.search(rf"#define {name} \"", text):
            fail(f"include/ddem/version.hpp defines no string {name}")
    m = re.search(r'#define DDEM_GIT_DESCRIBE "([^"]*)"', text)
    ARGS.git_describe = m.group(1)


def cmake_consumer(prefix, work):
    build = os.path.join(work, "consumer-cmake")
    shutil.rmtree(build, ignore_errors=True)
    # Only the prefix: nothing of the build tree may leak into the consumer.
    run("configure consumer (find_package)",
        [ARGS.cmake, "-S", os.path.join(ARGS.source, "tests/install/consumer"), "-B", build,
         f"-DCMAKE_PREFIX_PATH={prefix}", f"-DCMAKE_CXX_COMPILER={ARGS.cxx}",
         f"-DCMAKE_C_COMPILER={ARGS.c}", f"-DCMAKE_BUILD_TYPE={ARGS.build_type}"])
    cache = open(os.path.join(build, "CMakeCache.txt")).read()
    if f"ddem_DIR:PATH={prefix}/{ARGS.libdir}/cmake/ddem" not in cache:
        fail(f"consumer did not find ddem in {prefix}")
    run("build consumer (find_package)", [ARGS.cmake, "--build", build])
    out = run("run consumer (find_package)",
              [ARGS.mpiexec, "-n", "1", os.path.join(build, "ddem_consumer")], cwd=build)
    check_consumer_output("find_package", out)


def pkgconfig_consumer(prefix, lib, work):
    env = dict(os.environ, PKG_CONFIG_PATH=os.path.join(lib, "pkgconfig"))
    version = run("pkg-config --modversion", [ARGS.pkg_config, "--modversion", "ddem"],
                  env=env).strip()
    if version != ARGS.version:
        fail(f"pkg-config --modversion ddem: {version}, expected {ARGS.version}")
    flags = run("pkg-config --cflags --libs", [ARGS.pkg_config, "--cflags", "--libs", "ddem"],
                env=env).split()
    includes = [os.path.realpath(f[2:]) for f in flags if f.startswith("-I")]
    if os.path.realpath(os.path.join(prefix, "include")) not in includes:
        fail(f"pkg-config --cflags gives no -I{prefix}/include: {' '.join(flags)}")
    libdirs = [os.path.realpath(f[2:]) for f in flags if f.startswith("-L")]
    if os.path.realpath(lib) not in libdirs or "-lddem_core" not in flags:
        fail(f"pkg-config --libs gives no -L{lib} -lddem_core: {' '.join(flags)}")
    build = os.path.join(work, "consumer-pkgconfig")
    shutil.rmtree(build, ignore_errors=True)
    os.makedirs(build)
    exe = os.path.join(build, "ddem_consumer")
    run("build consumer (pkg-config)",
        [ARGS.cxx, "-std=c++20", os.path.join(ARGS.source, "tests/install/consumer/main.cpp"),
         "-o", exe] + flags)
    out = run("run consumer (pkg-config)", [ARGS.mpiexec, "-n", "1", exe], cwd=build)
    check_consumer_output("pkg-config", out)


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    for name in ("build", "source", "work", "mpiexec", "cmake", "pkg-config", "cxx", "c",
                 "libdir", "build-type", "version"):
        ap.add_argument(f"--{name}", required=True)
    ARGS = ap.parse_args()
    work = os.path.abspath(ARGS.work)
    prefix = os.path.join(work, "prefix")
    shutil.rmtree(prefix, ignore_errors=True)
    os.makedirs(work, exist_ok=True)

    run("cmake --install", [ARGS.cmake, "--install", ARGS.build, "--prefix", prefix])
    lib = installed_files(prefix)
    check_version_header(prefix)
    out = run("installed ddem --version",
              [ARGS.mpiexec, "-n", "1", os.path.join(prefix, "bin/ddem"), "--version"])
    if f"ddem {ARGS.version} (git {ARGS.git_describe})" not in out:
        fail(f"installed ddem --version does not name {ARGS.version} and {ARGS.git_describe}:"
             f"\n{out}")
    cmake_consumer(prefix, work)
    pkgconfig_consumer(prefix, lib, work)
    print("install_consumer: all checks passed", flush=True)


if __name__ == "__main__":
    main()
