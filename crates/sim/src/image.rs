//! Images: grey (the robot cameras, with their R, G, B too when they are colour ones) and RGB
//! (the overview), with PNG output.

use std::io::Write;
use std::path::Path;

use crate::error::SimError;

/// An 8-bit grey image, row-major, top row first; from colour cameras
/// ([`crate::SimConfig::colour_cameras`]) also the colour its grey is the luma of.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct GreyImage {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
    /// `3 * width * height` bytes, R G B per pixel, from colour cameras; empty otherwise.
    pub rgb: Vec<u8>,
}

/// An 8-bit RGB image, row-major, top row first.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    /// `3 * width * height` bytes, R G B per pixel.
    pub pixels: Vec<u8>,
}

impl GreyImage {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Self {
        GreyImage {
            width,
            height,
            pixels: vec![0; width * height],
            rgb: Vec::new(),
        }
    }

    /// Resizes (contents unspecified afterwards) if the size differs; the colour is dropped.
    pub fn resize(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.pixels.resize(width * height, 0);
        self.rgb.clear();
    }

    /// Whether the image carries its colour ([`GreyImage::rgb`]).
    pub fn has_colour(&self) -> bool {
        !self.rgb.is_empty() && self.rgb.len() == 3 * self.pixels.len()
    }

    /// The pixel at column `x`, row `y`.
    pub fn get(&self, x: usize, y: usize) -> u8 {
        self.pixels[y * self.width + x]
    }

    /// The colour of the pixel at column `x`, row `y`: its R, G, B when the image has them, else
    /// the grey three times.
    pub fn get_rgb(&self, x: usize, y: usize) -> [u8; 3] {
        let k = y * self.width + x;
        if self.has_colour() {
            [self.rgb[3 * k], self.rgb[3 * k + 1], self.rgb[3 * k + 2]]
        } else {
            [self.pixels[k]; 3]
        }
    }

    /// Writes a PNG file atomically (temporary file, fsync, rename): RGB when the image carries
    /// its colour, else grey.
    pub fn save_png(&self, path: &Path) -> Result<(), SimError> {
        if self.has_colour() {
            write_png(path, self.width, self.height, png::ColorType::Rgb, &self.rgb)
        } else {
            write_png(path, self.width, self.height, png::ColorType::Grayscale, &self.pixels)
        }
    }
}

impl RgbImage {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Self {
        RgbImage {
            width,
            height,
            pixels: vec![0; 3 * width * height],
        }
    }

    /// Resizes (contents unspecified afterwards) if the size differs.
    pub fn resize(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.pixels.resize(3 * width * height, 0);
    }

    /// Writes a PNG file atomically (temporary file, fsync, rename).
    pub fn save_png(&self, path: &Path) -> Result<(), SimError> {
        write_png(path, self.width, self.height, png::ColorType::Rgb, &self.pixels)
    }
}

/// Encodes a PNG in memory.
pub fn encode_png(width: usize, height: usize, colour: png::ColorType, data: &[u8]) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, width as u32, height as u32);
        enc.set_color(colour);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(data).map_err(|e| e.to_string())?;
    }
    Ok(bytes)
}

fn write_png(path: &Path, width: usize, height: usize, colour: png::ColorType, data: &[u8]) -> Result<(), SimError> {
    let err = |message: String| SimError::Image {
        path: path.to_path_buf(),
        message,
    };
    let bytes = encode_png(width, height, colour, data).map_err(err)?;
    atomic_write(path, &bytes).map_err(|e| err(e.to_string()))
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, fsync, rename.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}
