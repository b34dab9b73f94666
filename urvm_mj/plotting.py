"""matplotlib for the figures of experiments and studies, headless (Agg), or None when it is not
installed (figures are optional: ``pip install 'urvm-mj[plot]'``)."""


def pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        return plt
    except ImportError:
        return None
