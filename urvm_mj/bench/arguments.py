"""The benches' option types: argparse refuses a bad value naming the option."""
import argparse
import math


def number(kind=int, minimum=1, *, above=False):
    """An argparse ``type`` for a finite ``kind`` (int or float) >= ``minimum`` (> with ``above``):
    a bad value is refused by argparse, naming the option (``argument --steps: must be >= 1, got 0``)
    instead of failing later in the bench (zero rollout cases crash mujoco.rollout)."""
    word = "a whole number" if kind is int else "a number"
    bound = f"> {minimum}" if above else f">= {minimum}"

    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {word} {bound}, got {text!r}") from None
        if not math.isfinite(v) or v < minimum or (above and v == minimum):
            raise argparse.ArgumentTypeError(f"must be {word} {bound}, got {text}")
        return v
    parse.__name__ = kind.__name__    # argparse names the type in its own messages
    return parse
