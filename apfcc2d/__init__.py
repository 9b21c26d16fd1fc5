"""apfcc2d: APF fused with collision cones, among moving obstacles, in a pymunk world."""

__version__ = "0.1.0"
