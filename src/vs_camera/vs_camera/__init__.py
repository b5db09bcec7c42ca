"""Camera node for a real device, a video file or an image folder (OpenCV)."""
