"""InterRep and baseline features (pure, jittable, vmap over images)."""
from interrep_mjx.features.interrep import (back_project, interrep, nearest, object_patch_mean,
                                            patch_index, sample_pixels)
from interrep_mjx.features.registry import (FEATURES, PAPER_FEATURES, PAPER_NAMES, STATE, check_feature,
                                            is_privileged, make_visual_pipeline, uses_vision, visual_dim,
                                            visual_feature)

__all__ = ["FEATURES", "PAPER_FEATURES", "PAPER_NAMES", "STATE", "back_project", "check_feature", "interrep",
           "is_privileged", "make_visual_pipeline",
           "nearest", "object_patch_mean", "patch_index", "sample_pixels", "uses_vision", "visual_dim",
           "visual_feature"]
