"""The `jaxvo` command line: parses a subcommand and dispatches to the library.

This file is intentionally kept short. Each subcommand lives in `jaxvo/commands/<name>.py`,
which defines `register(subparsers)`; the parser it adds sets `func(args) -> int`.
Subcommand modules are imported lazily so that `jaxvo eval --help` does not import JAX.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from jaxvo.runtime import UserError, enable_compilation_cache

# name -> (module, one-line help). Order is the order shown in `jaxvo --help`.
_COMMANDS = {
    "demo": ("jaxvo.commands.demo", "run the main job: pretrained model, unseen sequence, three modes"),
    "synth": ("jaxvo.commands.synth", "render a synthetic sequence in KITTI or TUM layout"),
    "pretrain": ("jaxvo.commands.pretrain", "meta-pretrain the VO network"),
    "adapt": ("jaxvo.commands.adapt", "run a model on a sequence while it adapts online"),
    "baseline": ("jaxvo.commands.baseline", "classical monocular VO (KLT + essential matrix) on a sequence"),
    "eval": ("jaxvo.commands.eval", "evaluate a trajectory against ground truth"),
    "depth": ("jaxvo.commands.depth", "predict depth maps of images with a pretrained model"),
}


# Commands that compile XLA programs; they use the persistent compilation cache.
_COMPILING = ("demo", "pretrain", "adapt")


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="jaxvo", description=__doc__.splitlines()[0])
    from jaxvo import __version__

    parser.add_argument("--version", action="version", version=f"jaxvo {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    # Only import the module of the subcommand asked for (others get a stub for --help).
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_) in _COMMANDS.items():
        if name == wanted:
            importlib.import_module(module).register(sub)
        else:
            sub.add_parser(name, help=help_)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0 if args.command is None else 2
    if args.command in _COMPILING:
        enable_compilation_cache()
    try:
        return int(args.func(args) or 0)
    except (UserError, FileNotFoundError, ValueError) as e:
        # Loaders and parsers raise these with the file/line/field named; show them plainly.
        if isinstance(e, FileNotFoundError) and e.filename and str(e.filename) not in str(e):
            msg = f"{e.strerror or e}: {e.filename}"
        else:
            msg = str(e)
        print(f"jaxvo {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
