"""bvhtune's CLI with one LLVM command-line option set first (env LLVMOPT), for ab.sh."""
import os, sys

if os.environ.get("LLVMOPT"):
    import llvmlite.binding as llvm
    llvm.set_option("", os.environ["LLVMOPT"])
from bvhtune.cli.main import main
sys.exit(main(sys.argv[1:]))
