"""Objects: procedural default set and the mesh -> convex-hull pipeline."""
from interrep_mjx.assets.pipeline import (EMBEDDED, MeshShape, ObjectAsset, ObjectError, closest_shapes, default_config,
                                          default_objects, load_mesh, load_object_dir, load_objects, parse_names, process_mesh,
                                          process_objects, select_objects)

__all__ = ["EMBEDDED", "MeshShape", "ObjectAsset", "ObjectError", "closest_shapes", "default_config", "default_objects", "load_mesh",
           "load_object_dir", "load_objects", "parse_names", "process_mesh", "process_objects", "select_objects"]
