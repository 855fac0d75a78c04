"""Initial conditions: shock tubes, uniform boxes, glasses and synthetic density fields."""
