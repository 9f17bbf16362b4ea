<?xml version="1.0"?>
<opencv_storage>
<image_width>256</image_width>
<image_height>243</image_height>
<M1 type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt><data>1 0 1 0 1 1 0 0 1</data></M1>
</opencv_storage>
