//! What a parser may ask the builder about what it has built: a texture's average (for a
//! format whose constant parameters the builder's textures cannot hold, such as glTF's
//! metallic-roughness maps), and leaving out the default material a format never uses.
use super::SceneBuilder;
use glam::Vec3;

impl SceneBuilder {
    /// The average of texture `name` (added with [`SceneBuilder::texture`]) over its texels;
    /// `None` for a name not added.
    pub fn texture_average(&self, name: &str) -> Option<Vec3> {
        self.textures.get(name).map(|t| t.average())
    }

    /// Removes the default material every scene starts with when no shape uses it, so a
    /// format whose shapes all name their own material (glTF) lists only those. Call it
    /// before [`SceneBuilder::finish`]; material ids given out before it shift down by one.
    pub fn drop_unused_default_material(&mut self) {
        let scene = &mut self.scene;
        let shapes = || scene.shapes.iter().chain(scene.objects.iter().flat_map(|o| &o.shapes));
        if scene.materials.is_empty() || shapes().any(|s| s.material == 0) {
            return;
        }
        scene.materials.remove(0);
        for s in scene.shapes.iter_mut().chain(scene.objects.iter_mut().flat_map(|o| &mut o.shapes)) {
            s.material -= 1;
        }
        self.named_materials.values_mut().for_each(|i| *i -= 1);
    }
}
