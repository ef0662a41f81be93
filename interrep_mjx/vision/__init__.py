"""Vision encoders (ViT-S/16, ResNet-50), checkpoint loaders, MAE pretraining."""
from interrep_mjx.vision.checkpoints import CheckpointError, LoadReport, read_torch_state_dict
from interrep_mjx.vision.encoder import (ENCODERS, Encoder, encoder_from_fn, make_encoder, save_compact,
                                         save_encoder)
from interrep_mjx.vision.vit import ResNet50, ViT

__all__ = ["CheckpointError", "ENCODERS", "Encoder", "LoadReport", "ResNet50", "ViT", "encoder_from_fn",
           "make_encoder", "read_torch_state_dict", "save_compact", "save_encoder"]
