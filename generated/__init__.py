"""impulsekit.generated: the bundled models' artifacts (generated files; see README.md here)."""

if __name__ != "impulsekit.generated":
    raise ImportError(f"this folder is the package impulsekit.generated: `import impulsekit`, not `import {__name__}`")
