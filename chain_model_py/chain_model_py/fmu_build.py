"""``chain-model fmu``: the chain drive as an FMI 2.0 co-simulation FMU.

pythonfmu packs the slave (``fmu_slave``), a copy of chain_model_py and the
parameter file the FMU starts from; this module then puts the FMU's own
entry points (``fmu_shim.c``, compiled here with the host's C compiler) in
front of pythonfmu's launcher, so that a refused value returns fmi2Error
rather than fmi2Fatal.  The FMU runs on 64-bit Linux (pythonfmu's launcher
for Windows carries no such entry points and is left out).
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import zipfile

from .model import ChainModel
from .outputs import output_file
from .parameters import ChainParams
from .paramfile import parameter_file_text

MODEL_IDENTIFIER = "ChainDrive"
"""The slave's class name: pythonfmu names the FMU's library after it."""
LAUNCHER = "pythonfmu-export.so"
"""pythonfmu's launcher's name in the FMU, beside the entry points (fmu_shim.c)."""
HOST_PACKAGES = ("numpy", "scipy", "PyYAML")
"""What chain_model_py imports at run time: the host's Python needs them."""
HERE = os.path.dirname(os.path.abspath(__file__))


class FmuBuildError(ValueError):
    """The FMU cannot be built here: no pythonfmu, no C compiler, not Linux x86-64."""


def _start_values(params: ChainParams, folder: str) -> ChainParams:
    """``params`` with an efficiency map copied into ``folder`` (the FMU's
    resources) and named relative to it."""
    path = str(params.values["model.efficiency_map_file"])
    if not path:
        return params
    source = path if os.path.isabs(path) or not params.base_dir else os.path.join(params.base_dir, path)
    name = os.path.basename(source)
    try:
        shutil.copyfile(source, os.path.join(folder, name))
    except OSError as exc:
        raise FmuBuildError(f"model.efficiency_map_file: cannot copy {source} into the FMU: {exc.strerror}") from None
    return params.with_values({"model.efficiency_map_file": name})


def _requirements() -> str:
    lines = ["# What the FMU's Python needs (`pythonfmu deploy -f ChainDrive.fmu` installs it)."]
    for package in HOST_PACKAGES:
        try:
            lines.append(f"{package}=={importlib.metadata.version(package)}")
        except importlib.metadata.PackageNotFoundError:
            lines.append(package)
    return "\n".join(lines) + "\n"


def _compile_entry_points(folder: str) -> str:
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise FmuBuildError("no C compiler (cc or gcc, or set CC) to build the FMU's entry points")
    library = os.path.join(folder, f"{MODEL_IDENTIFIER}.so")
    command = [compiler, "-shared", "-fPIC", "-O2", "-pthread", "-o", library, os.path.join(HERE, "fmu_shim.c"), "-ldl"]
    try:
        done = subprocess.run(command, capture_output=True, text=True, check=False)
    except OSError as exc:
        raise FmuBuildError(f"cannot run the C compiler {compiler}: {exc.strerror}") from None
    if done.returncode != 0:
        first = (done.stderr.strip().splitlines() or ["no message"])[0]
        raise FmuBuildError(f"the C compiler {compiler} failed on the FMU's entry points: {first}")
    return library


def _pack(script_dir: str, folder: str, project: list[str]) -> str:
    """pythonfmu's FMU of the slave; sys.path and sys.modules as they were."""
    try:
        from pythonfmu import FmuBuilder
    except ImportError:
        raise FmuBuildError("pythonfmu is not installed (pip install pythonfmu)") from None
    path, modules = list(sys.path), set(sys.modules)
    try:
        built = FmuBuilder.build_FMU(
            os.path.join(script_dir, "fmu_slave.py"),
            dest=os.path.join(folder, f"{MODEL_IDENTIFIER}.fmu"),
            project_files=[script_dir, *project],
        )
    finally:
        # The builder imports the script as a top-level module from the
        # package's folder, whose modules would shadow others by name.
        sys.path[:] = path
        for name in set(sys.modules) - modules:
            if not name.startswith(("chain_model_py", "pythonfmu", "xml")):
                del sys.modules[name]
    return str(built)


def build_fmu(output: str, params: ChainParams) -> None:
    """Write the FMU to ``output``, its parameters' start values ``params``'
    (its sprocket sets too); whole or not at all."""
    ChainModel(params)  # an efficiency map that does not load is named as the user gave it, not as packed
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuBuildError(f"the FMU is built on 64-bit Linux only (pythonfmu's launcher), not {platform.platform()}")
    with tempfile.TemporaryDirectory(prefix="chain_drive_fmu_") as folder:
        resources = os.path.join(folder, "resources")
        os.mkdir(resources)
        params = _start_values(params, resources)
        for name, text in (
            ("parameters.yaml", parameter_file_text(params.values, "The chain drive FMU's start values.")),
            ("requirements.txt", _requirements()),
        ):
            with open(os.path.join(resources, name), "w", encoding="utf-8") as f:
                f.write(text)
        files = [os.path.join(resources, name) for name in sorted(os.listdir(resources))]
        built = _pack(HERE, folder, files)
        entry_points = _compile_entry_points(folder)
        binaries = f"binaries/linux64/{MODEL_IDENTIFIER}.so"
        with (
            output_file(output) as partial,
            zipfile.ZipFile(built) as source,
            zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as fmu,
        ):
            for item in source.infolist():
                if item.filename.startswith("binaries/") or item.filename.endswith("fmu_shim.c"):
                    continue  # the launcher goes beside the entry points; their source is compiled
                fmu.writestr(item, source.read(item))
            fmu.writestr(f"binaries/linux64/{LAUNCHER}", source.read(binaries))
            fmu.write(entry_points, binaries)
