# Spack package of ddem (CMakePackage). Put it in a Spack repository as packages/ddem/package.py
# (scripts/packaging/README.md). Spack >= 0.20; with Spack >= 1.0 add
#   from spack_repo.builtin.build_systems.cmake import CMakePackage
# below the first import.
from spack.package import *


class Ddem(CMakePackage):
    """ddem: a C++20/MPI solver for the 3D deformable discrete element method (particles whose
    contacts deform them through a nonlocal strain), with PETSc, parallel HDF5, METIS and Qhull.
    Installs the programs ddem and ddem_bench, the static library ddem_core (CMake package
    ddem, target ddem::ddem; pkg-config file ddem.pc) and its headers."""

    # Set git to the project's repository; `spack develop` / `spack dev-build` work on a local
    # checkout without it.
    git = "https://github.com/OWNER/ddem.git"

    version("main", branch="main")

    variant("tests", default=False,
            description="Build the test suite (GoogleTest); `spack install --test=root` runs it")
    variant("build_type", default="Release", description="CMake build type",
            values=("Debug", "Release", "RelWithDebInfo", "MinSizeRel"))

    depends_on("cmake@3.20:", type="build")
    depends_on("pkgconfig", type="build")
    depends_on("git", type="build")  # the version header records `git describe`

    depends_on("mpi")
    depends_on("petsc+mpi")
    depends_on("hdf5+mpi")
    depends_on("metis")
    depends_on("qhull")
    depends_on("eigen@3.3:")
    depends_on("yaml-cpp")

    depends_on("googletest", type="build", when="+tests")
    depends_on("benchmark", type="build", when="+tests")
    depends_on("python@3:", type="test", when="+tests")
    depends_on("py-numpy", type="test", when="+tests")
    depends_on("py-h5py", type="test", when="+tests")
    depends_on("py-pyyaml", type="test", when="+tests")

    # C++20 (concepts, ranges).
    conflicts("%gcc@:10", msg="ddem needs C++20: GCC 11 or newer")
    conflicts("%clang@:13", msg="ddem needs C++20: Clang 14 or newer")

    def cmake_args(self):
        spec = self.spec
        args = [
            self.define_from_variant("DDEM_BUILD_TESTS", "tests"),
            self.define("MPI_C_COMPILER", spec["mpi"].mpicc),
            self.define("MPI_CXX_COMPILER", spec["mpi"].mpicxx),
            self.define("MPIEXEC_EXECUTABLE", join_path(spec["mpi"].prefix.bin, "mpiexec")),
            self.define("HDF5_PREFER_PARALLEL", True),
            self.define("METIS_ROOT", spec["metis"].prefix),
            self.define("Qhull_ROOT", spec["qhull"].prefix),
        ]
        return args

    def check(self):
        # The quick part of the suite (`spack install --test=root ddem+tests`); the tests
        # labelled long take many minutes.
        ctest = Executable(self.spec["cmake"].prefix.bin.ctest)
        with working_dir(self.build_directory):
            ctest("--output-on-failure", "-LE", "long")
