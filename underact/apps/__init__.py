"""The apps layer: the ``underact`` command line, the paper's reproduction
and the benchmarks' library side."""
