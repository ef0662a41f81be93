"""Objects: procedural default set and the mesh -> convex-hull pipeline."""
from interrep_mjx.assets.pipeline import (ObjectAsset, ObjectError, default_config, default_objects,
                                          load_mesh, load_object_dir, process_mesh)

__all__ = ["ObjectAsset", "ObjectError", "default_config", "default_objects", "load_mesh",
           "load_object_dir", "process_mesh"]
