"""The package list of the kanegen distribution; every other setting is in pyproject.toml.

``templates/`` stays at the top of the checkout (Jinja and plain C, read by people and
compilers there) and installs as ``codegen/templates/``, where :mod:`codegen.paths`
finds it. pyproject.toml can give either a found package set or an explicit list, not
a found set plus one mapped folder, hence this file. Every folder is listed as a
package (``codegen.robots``, ``codegen.templates.c``, ...), so that setuptools installs
every file in it; new modules, robots, generated packages and template folders are
picked up without editing anything.
"""

from setuptools import find_namespace_packages, setup

SKIP = ["*__pycache__*"]
PACKAGES = find_namespace_packages(
    include=["codegen", "codegen.*", "sim", "sim.*", "generated", "generated.*"], exclude=SKIP)
TEMPLATES = ["codegen.templates", *(f"codegen.templates.{name}" for name in
                                    find_namespace_packages(where="templates", exclude=SKIP))]

setup(
    packages=[*PACKAGES, *TEMPLATES],
    package_dir={"codegen.templates": "templates"},
    # Data: every file of the robot and template folders (the bench's harness templates
    # included) and of the generated packages (sources, manifest, CasADi files); never
    # caches or build products.
    package_data={name: ["*"] for name in [*TEMPLATES, "codegen.robots", "sim.sweep.studies",
                                           "sim.bench.templates"]}
    | {name: ["*.c", "*.h", "*.json", "*.casadi", "*.txt"]
       for name in PACKAGES if name.startswith("generated.")}
    | {name: ["*.j2"] for name in PACKAGES   # a backend's own templates, in its folder
       if name.startswith("codegen.emit.backends.")},
    exclude_package_data={"": ["*.pyc", "*.so", "*.o"]},
)
