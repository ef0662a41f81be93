"""Shared argument handling of the examples: which objects, how many hull slots."""

import argparse

import interrep_mjx  # noqa: F401  (CPU pin before jax starts)
from interrep_mjx import default_objects, make_env


def parser(doc: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=doc)
    p.add_argument("--objects", default=None, help="comma list of embedded object names (default: all)")
    p.add_argument("--num-slots", type=int, default=4, help="convex pieces per object")
    return p


def env_from(args, **config):
    names = args.objects.split(",") if args.objects else None
    return make_env("adroit_grasp", default_objects(names=names), dict(num_slots=args.num_slots, **config))
