"""Objects: procedural default set and the mesh -> convex-hull pipeline."""
from interrep_mjx.assets.pipeline import (EMBEDDED, ObjectAsset, ObjectError, default_config, default_objects,
                                          load_mesh, load_object_dir, load_objects, parse_names, process_mesh)

__all__ = ["EMBEDDED", "ObjectAsset", "ObjectError", "default_config", "default_objects", "load_mesh",
           "load_object_dir", "load_objects", "parse_names", "process_mesh"]
