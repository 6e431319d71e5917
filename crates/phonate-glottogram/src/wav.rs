//! WAV input: measured glottograms (area, EGG) and flow recordings usually come
//! as RIFF/WAVE files (Microsoft/IBM, "Multimedia Programming Interface and
//! Data Specifications 1.0", 1991: the `fmt ` and `data` chunks; the
//! WAVE_FORMAT_EXTENSIBLE sub-format from Microsoft's "Multiple channel audio
//! data and WAVE files", 2001). Read: integer PCM of 16, 24 or 32 bits and
//! 32-bit IEEE float, any channel count, one channel picked. A small reader of
//! our own: the two chunks are all a recording needs, and the inputs are
//! already in memory (read through the bounded reader every graph input uses).

/// One channel of a WAV file.
#[derive(Clone, Debug, PartialEq)]
pub struct WavChannel {
    pub sample_rate_hz: f64,
    /// Integer PCM as a fraction of full scale (x / 2^(bits−1), in [−1, 1));
    /// float samples as written.
    pub samples: Vec<f64>,
}

/// True when `bytes` start like a RIFF/WAVE file (how a WAV input is told from a CSV).
pub fn is_wav(bytes: &[u8]) -> bool {
    bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WAVE"
}

/// Splits a trailing `#N` channel choice off a file name (`take.wav#2` →
/// (`take.wav`, Some(2))); channels count from 1. A `#` not followed by
/// digits only is part of the name.
pub fn split_channel(name: &str) -> (&str, Option<usize>) {
    match name.rsplit_once('#') {
        Some((file, n)) if !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) => (file, n.parse().ok()),
        _ => (name, None),
    }
}

/// The sample layout from the `fmt ` chunk.
struct Format {
    float: bool,
    bits: u16,
    channels: usize,
    sample_rate_hz: f64,
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn parse_format(c: &[u8]) -> Result<Format, String> {
    if c.len() < 16 {
        return Err(format!("the `fmt ` chunk has {} bytes, fewer than the 16 it needs", c.len()));
    }
    let mut tag = u16_at(c, 0);
    if tag == 0xFFFE {
        // WAVE_FORMAT_EXTENSIBLE: the real tag is the first two bytes of the sub-format GUID.
        if c.len() < 26 {
            return Err("the extensible `fmt ` chunk is truncated before its sub-format".into());
        }
        tag = u16_at(c, 24);
    }
    let (channels, rate, bits) = (u16_at(c, 2) as usize, u32_at(c, 4), u16_at(c, 14));
    let float = match (tag, bits) {
        (1, 16 | 24 | 32) => false,
        (3, 32) => true,
        (1, b) => return Err(format!("{b}-bit integer PCM is not supported (16, 24 or 32 bits, or 32-bit float)")),
        (3, b) => return Err(format!("{b}-bit float is not supported (32-bit float, or 16/24/32-bit integer PCM)")),
        (t, _) => return Err(format!("format tag {t:#06x} is not supported (integer PCM, 1, or IEEE float, 3)")),
    };
    if channels == 0 || rate == 0 {
        return Err(format!("the `fmt ` chunk declares {channels} channels at {rate} Hz"));
    }
    Ok(Format { float, bits, channels, sample_rate_hz: rate as f64 })
}

/// Channel `channel` (from 1; None: the file must be mono) of the WAV in `bytes`.
/// Errors say what is wrong and where (chunk, byte offset, channel).
pub fn read_wav_channel(bytes: &[u8], channel: Option<usize>) -> Result<WavChannel, String> {
    if !is_wav(bytes) {
        return Err("not a RIFF/WAVE file".into());
    }
    let (mut at, mut format, mut data) = (12usize, None, None);
    while at + 8 <= bytes.len() {
        let (id, size) = (&bytes[at..at + 4], u32_at(bytes, at + 4) as usize);
        let body = at + 8;
        if body + size > bytes.len() {
            let name = String::from_utf8_lossy(id);
            return Err(format!("truncated: the `{name}` chunk at byte {at} declares {size} bytes, but the file ends {} bytes after its header", bytes.len() - body));
        }
        match id {
            b"fmt " => format = Some(parse_format(&bytes[body..body + size])?),
            b"data" => data = Some(&bytes[body..body + size]),
            _ => {}
        }
        // Chunks are padded to an even length.
        at = body + size + size % 2;
    }
    let f = format.ok_or("no `fmt ` chunk (truncated or not a WAV)")?;
    let data = data.ok_or("no `data` chunk (truncated?)")?;
    let ch = match channel {
        None if f.channels == 1 => 0,
        None => return Err(format!("it has {} channels; pick one with FILE.wav#N (1 = the first)", f.channels)),
        Some(n) if n >= 1 && n <= f.channels => n - 1,
        Some(n) => return Err(format!("channel {n} does not exist: the file has {} channel(s), numbered from 1", f.channels)),
    };
    let width = f.bits as usize / 8;
    let frame = width * f.channels;
    if data.len() % frame != 0 {
        return Err(format!("truncated: the `data` chunk has {} bytes, not a whole number of {frame}-byte frames", data.len()));
    }
    if data.is_empty() {
        return Err("the `data` chunk holds no samples".into());
    }
    let full_scale = (1u64 << (f.bits - 1)) as f64;
    let samples = data
        .chunks_exact(frame)
        .map(|fr| {
            let s = &fr[ch * width..(ch + 1) * width];
            match (f.float, width) {
                (true, _) => f32::from_le_bytes([s[0], s[1], s[2], s[3]]) as f64,
                (false, 2) => i16::from_le_bytes([s[0], s[1]]) as f64 / full_scale,
                // 24-bit: sign-extend through the top byte of an i32.
                (false, 3) => (i32::from_le_bytes([0, s[0], s[1], s[2]]) >> 8) as f64 / full_scale,
                _ => i32::from_le_bytes([s[0], s[1], s[2], s[3]]) as f64 / full_scale,
            }
        })
        .collect::<Vec<f64>>();
    if let Some((i, v)) = samples.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(format!("sample {i} of channel {} is {v}, not a finite number", ch + 1));
    }
    Ok(WavChannel { sample_rate_hz: f.sample_rate_hz, samples })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A canonical WAV (44-byte header) of `frames` (one Vec per frame).
    fn wav(tag: u16, bits: u16, rate: u32, frames: &[Vec<i64>]) -> Vec<u8> {
        let channels = frames[0].len() as u16;
        let width = bits as usize / 8;
        let mut data = Vec::new();
        for fr in frames {
            for &v in fr {
                data.extend_from_slice(&v.to_le_bytes()[..width]);
            }
        }
        let mut b = Vec::new();
        b.extend_from_slice(b"RIFF");
        b.extend_from_slice(&(36 + data.len() as u32).to_le_bytes());
        b.extend_from_slice(b"WAVEfmt ");
        b.extend_from_slice(&16u32.to_le_bytes());
        b.extend_from_slice(&tag.to_le_bytes());
        b.extend_from_slice(&channels.to_le_bytes());
        b.extend_from_slice(&rate.to_le_bytes());
        b.extend_from_slice(&(rate * (width as u32) * channels as u32).to_le_bytes());
        b.extend_from_slice(&((width as u16) * channels).to_le_bytes());
        b.extend_from_slice(&bits.to_le_bytes());
        b.extend_from_slice(b"data");
        b.extend_from_slice(&(data.len() as u32).to_le_bytes());
        b.extend_from_slice(&data);
        b
    }

    #[test]
    fn when_pcm_of_each_width_expect_fraction_of_full_scale() {
        // −2^(bits−1) is −1 exactly and 2^(bits−2) is ½ (the format's definition).
        for bits in [16u16, 24, 32] {
            let h = 1i64 << (bits - 1);
            let w = wav(1, bits, 8000, &[vec![-h, 7], vec![h / 2, 0]]);
            let c = read_wav_channel(&w, Some(1)).unwrap();
            assert_eq!((c.sample_rate_hz, c.samples.clone()), (8000.0, vec![-1.0, 0.5]), "{bits} bits");
            assert_eq!(read_wav_channel(&w, Some(2)).unwrap().samples, vec![7.0 / h as f64, 0.0]);
        }
    }

    #[test]
    fn when_float_expect_values_as_written() {
        let bits = |x: f32| x.to_bits() as i64;
        let w = wav(3, 32, 44100, &[vec![bits(0.125)], vec![bits(-3.5)]]);
        assert_eq!(read_wav_channel(&w, None).unwrap().samples, vec![0.125, -3.5]);
    }

    #[test]
    fn when_bad_wav_expect_message_saying_what() {
        let w = wav(1, 16, 8000, &[vec![1, 2], vec![3, 4]]);
        assert!(read_wav_channel(&w, None).unwrap_err().contains("2 channels; pick one"));
        assert!(read_wav_channel(&w, Some(3)).unwrap_err().contains("channel 3 does not exist"));
        assert!(read_wav_channel(&w[..w.len() - 2], Some(1)).unwrap_err().contains("truncated: the `data` chunk at byte 36"));
        assert!(read_wav_channel(&wav(1, 8, 8000, &[vec![1]]), None).unwrap_err().contains("8-bit integer PCM is not supported"));
        assert!(read_wav_channel(&wav(2, 16, 8000, &[vec![1]]), None).unwrap_err().contains("format tag 0x0002"));
        assert_eq!(split_channel("a.wav#2"), ("a.wav", Some(2)));
        assert_eq!(split_channel("data/t.csv#ii"), ("data/t.csv#ii", None));
    }
}
