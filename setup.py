"""Build of the optional C fast path `harness.link._wire` (metadata: pyproject.toml).

The extension is optional: if it cannot be compiled the package installs without it and
`harness.link.codec` runs its Python code (`codec.NATIVE` is False; the test suite fails on
that unless HARNESS_ALLOW_PURE_PYTHON=1, so a silently failed build is noticed).
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "harness.link._wire",
            sources=["harness/link/_wire.c"],
            optional=True,
            # the same IEEE operations as the Python code: no contraction into FMA, no
            # fast-math, and sin/cos stay separate libm calls (not merged into sincos)
            extra_compile_args=[
                "-O2", "-ffp-contract=off", "-fno-fast-math",
                "-fno-builtin-sin", "-fno-builtin-cos", "-Wall",
            ],
        )
    ],
)
