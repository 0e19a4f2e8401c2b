"""The lowest layer: errors, argument checks, atomic file I/O, the kernel cache, BLAS threads,
progress bars and the compile notice. Imports nothing else of mbs (and no numpy at import
time: the package sets the BLAS threads through it before numpy loads)."""
