"""Build of the packages, their data and the optional C fast paths `harness.link._wire`,
`harness.aircraft._frame` and `controllers._kernels` (metadata: pyproject.toml).

The T2 model's source is the repository's top-level ``aircraft/`` (generated, committed); the
wheel carries it as ``harness/aircraft_data/`` (found with importlib.resources,
`harness.core.paths`), so a non-editable install flies the same files.

The extensions are optional: if one cannot be compiled the package installs without it and
the Python code it copies runs (`harness.core.native`, `controllers.kernels`; the test suite
fails on that unless HARNESS_ALLOW_PURE_PYTHON=1, so a silently failed build is noticed).
"""

from setuptools import Extension, find_namespace_packages, find_packages, setup

# the model folder, installed inside the package (not `harness.aircraft`: that name is kept
# for the JSBSim code); every file under aircraft/ is run-time data, each folder a data package
AIRCRAFT_DATA = "harness.aircraft_data"
DATA_PACKAGES = [AIRCRAFT_DATA, *(f"{AIRCRAFT_DATA}.{name}"
                                  for name in find_namespace_packages(where="aircraft"))]

# the card format's JSON Schema and the example cards (whose modelines name it by a relative
# path), installed as harness/card_data/ (harness.core.paths.card_schema_path)
CARD_DATA = "harness.card_data"

# the optional C fast paths (harness.core.native, controllers.kernels), each a tested copy of
# Python code
NATIVE_MODULES = ("harness.link._wire", "harness.aircraft._frame", "controllers._kernels")

setup(
    packages=[*find_packages(include=["harness*", "controllers*"]), *DATA_PACKAGES, CARD_DATA],
    package_dir={AIRCRAFT_DATA: "aircraft", CARD_DATA: "test_cards"},
    package_data={**{name: ["*"] for name in DATA_PACKAGES},
                  CARD_DATA: ["card.schema.json", "examples/*"],
                  "harness.aircraft": ["as_loaded_ic.xml"]},  # T2Sim.reset's initial conditions
    ext_modules=[
        Extension(
            name,
            sources=[name.replace(".", "/") + ".c"],
            optional=True,
            # the same IEEE operations as the Python code: no contraction into FMA, no
            # fast-math, and sin/cos stay separate libm calls (not merged into sincos)
            extra_compile_args=[
                "-O2", "-ffp-contract=off", "-fno-fast-math",
                "-fno-builtin-sin", "-fno-builtin-cos", "-Wall",
            ],
        )
        for name in NATIVE_MODULES
    ],
)
