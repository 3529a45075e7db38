"""Builds the SDK with the kestrel.v1 stubs generated from the repository's proto/ folder, so the
Python messages are always those of the U0 built from the same checkout."""

import pathlib

from setuptools import setup
from setuptools.command.build_py import build_py

PROTO = pathlib.Path(__file__).resolve().parent.parent.parent / "proto"


class BuildWithStubs(build_py):
    """`build_py`, then `grpc_tools.protoc` over proto/kestrel/v1/*.proto into the build tree."""

    def run(self):
        super().run()
        from grpc_tools import protoc

        out = pathlib.Path(self.build_lib)
        files = sorted(str(p.relative_to(PROTO)) for p in (PROTO / "kestrel" / "v1").glob("*.proto"))
        if not files:
            raise SystemExit(f"no .proto files under {PROTO}: build from a Kestrel checkout")
        args = ["grpc_tools.protoc", f"-I{PROTO}", f"--python_out={out}", f"--pyi_out={out}", f"--grpc_python_out={out}"]
        if protoc.main(args + files) != 0:
            raise SystemExit("protoc failed on " + ", ".join(files))
        for package in (out / "kestrel", out / "kestrel" / "v1"):
            (package / "__init__.py").touch()


setup(cmdclass={"build_py": BuildWithStubs})
