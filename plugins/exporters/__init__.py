"""Layer V exporter plugins: gnuplot, SVG/PNG floor plans, VRML97."""
