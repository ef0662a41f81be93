"""On-device ray-cast rendering: pinhole camera, ray kernels, the batched renderer."""
from interrep_mjx.render.camera import Camera, camera_from_model, pixel_rays, project
from interrep_mjx.render.renderer import BACKGROUND, HAND, OBJECT, OTHER, Look, Renderer

__all__ = ["BACKGROUND", "HAND", "OBJECT", "OTHER", "Camera", "Look", "Renderer", "camera_from_model",
           "pixel_rays", "project"]
