import sys, numpy as np, mitsuba as mi
mi.set_variant('scalar_rgb')
def load(p):
    a = np.array(mi.Bitmap(p).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False))
    return a[..., :3].astype(np.float64)
def lum(a): return 0.2126*a[...,0] + 0.7152*a[...,1] + 0.0722*a[...,2]
a, b = load(sys.argv[1]), load(sys.argv[2])   # a = irrgrad, b = mitsuba
la, lb = lum(a), lum(b)
floor = 0.01 * lb.mean()
mare = np.mean(np.abs(la - lb) / np.maximum(lb, floor))
mare_m = np.mean(np.abs(la[:, ::-1] - lb) / np.maximum(lb, floor))
print(f"mean lum irrgrad {la.mean():.5f} mitsuba {lb.mean():.5f} ratio {la.mean()/lb.mean():.4f}  MARE {mare:.4f}  MARE(mirrored) {mare_m:.4f}")
print("mean rgb irrgrad", a.reshape(-1,3).mean(0), "mitsuba", b.reshape(-1,3).mean(0))
h = a.shape[1]//2
print("red/green left half irrgrad %.3f mitsuba %.3f" % (a[:, :h//2, 0].mean()/a[:, :h//2, 1].mean(), b[:, :h//2, 0].mean()/b[:, :h//2, 1].mean()))
