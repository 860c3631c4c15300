"""Code generator: Jinja2 templates that render the fixed-point C model header."""
