"""Images and part hierarchies: a software renderer for shapes and point clouds, and an image
encoder into the latent space of a frozen StructureNet (image -> ``Shape``)."""
from .camera import Camera
from .image_io import crop_to_foreground, load_image
from .image_to_structure import ImageToStructure
from .render import label_color, render_mask, render_points, render_shape

__all__ = ["Camera", "render_shape", "render_points", "render_mask", "label_color", "load_image",
           "crop_to_foreground", "ImageToStructure"]
