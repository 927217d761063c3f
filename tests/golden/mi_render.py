import sys, mitsuba as mi, numpy as np
mi.set_variant('scalar_rgb')
scene_path, out, res, spp = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
scene = mi.load_file(scene_path, res=res, spp=spp)
img = mi.render(scene, spp=spp)
mi.util.write_bitmap(out, img)
a = np.array(img)
print(out, a.shape, a.reshape(-1,a.shape[-1]).mean(0))
