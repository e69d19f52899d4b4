motion: lissajous         # hold | lissajous
# amplitude and centre: [x y z (mm), θx θy θz ρ (deg)]; centre defaults to the geometry's
amplitude: [20, 15, 10, 3, 3, 3, 3]         # x y z [0, 1000] mm, θ [0, 180] deg, ρ [0, 90] deg
frequency_hz: [0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35]  # each [0, 100] Hz
encoder_resolution_mm: 0.001  # [1e-06, 1] mm
noise_mm: 0.0005          # [0, 10] mm
seed: 1                   # >= 0
presence: true
