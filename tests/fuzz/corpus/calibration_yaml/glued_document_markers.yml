%YAML:1.0
----imag2_widtAML:1.0
----imag2_width-ime_widthh-ime_width: ]
