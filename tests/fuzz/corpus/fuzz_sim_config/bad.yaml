motion: lissajous
frequency_hz: [1, 2]
noise_mm: -1
