<?xml version="1.0"?>
<scene version="3.0.0">
<shape type="cube">
</scene>