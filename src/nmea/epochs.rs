//! [`EpochDecoder`]: receiver bytes → completed epochs, the one place that runs the decoder into
//! the epoch accumulator (the gateway, `nmea check`, the dataset GPS log and the tests use it).

use super::{BadSentence, Decoder, EpochStats, FixAccumulator, GpsFix, NmeaStats};
use crate::time::Timestamp;

/// Framer, parser and accumulator of one stream.
#[derive(Debug)]
pub struct EpochDecoder {
    decoder: Decoder,
    epochs: FixAccumulator,
}

impl EpochDecoder {
    /// `allow_missing_checksum`: see [`super::Framer`].
    pub fn new(allow_missing_checksum: bool) -> Self {
        Self {
            decoder: Decoder::new(allow_missing_checksum),
            epochs: FixAccumulator::new(),
        }
    }

    /// Bytes read at monotonic `t`: the epochs they complete are appended to `out`, every
    /// rejected line goes to `on_bad` (already counted).
    pub fn push(
        &mut self,
        t: Timestamp,
        bytes: &[u8],
        out: &mut Vec<GpsFix>,
        mut on_bad: impl FnMut(BadSentence),
    ) {
        let epochs = &mut self.epochs;
        self.decoder.push(bytes, |r| match r {
            Ok(s) => epochs.push(&s, t, out),
            Err(bad) => on_bad(bad),
        });
    }

    /// End of the stream at `t`: the unterminated last line and the epoch in progress.
    pub fn finish(&mut self, t: Timestamp, out: &mut Vec<GpsFix>, on_bad: impl FnMut(BadSentence)) {
        let epochs = &mut self.epochs;
        let mut on_bad = on_bad;
        self.decoder.finish(|r| match r {
            Ok(s) => epochs.push(&s, t, out),
            Err(bad) => on_bad(bad),
        });
        out.extend(self.epochs.flush());
    }

    /// Ends the epoch in progress if its last sentence is older than `idle_ns` at `t`.
    pub fn flush_if_idle(&mut self, t: Timestamp, idle_ns: i64) -> Option<GpsFix> {
        self.epochs.flush_if_idle(t, idle_ns)
    }

    /// See [`FixAccumulator::arriving_since`].
    pub fn arriving_since(&self) -> Option<Timestamp> {
        self.epochs.arriving_since()
    }

    /// The decoder's counters (`fixes` left as the decoder has it: 0).
    pub fn nmea_stats(&self) -> NmeaStats {
        self.decoder.stats
    }

    pub fn epoch_stats(&self) -> EpochStats {
        self.epochs.stats
    }

    /// A whole recording at once (every line at time 0): its epochs in order, the decoder's
    /// counters with `fixes` = the valid ones, and the epoch counters.
    pub fn decode_all(
        bytes: &[u8],
        allow_missing_checksum: bool,
    ) -> (Vec<GpsFix>, NmeaStats, EpochStats) {
        let mut d = Self::new(allow_missing_checksum);
        let mut fixes = Vec::new();
        d.push(Timestamp::default(), bytes, &mut fixes, |_| {});
        d.finish(Timestamp::default(), &mut fixes, |_| {});
        let stats = NmeaStats {
            fixes: fixes.iter().filter(|f| f.valid).count() as u64,
            ..d.decoder.stats
        };
        (fixes, stats, d.epochs.stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn epoch(hhmmss: &str) -> String {
        let line = |body: String| {
            let cs = crate::nmea::checksum::xor_checksum(body.as_bytes());
            format!("${body}*{cs:02X}\r\n")
        };
        line(format!(
            "GPGGA,{hhmmss},2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,"
        )) + &line(format!(
            "GPRMC,{hhmmss},A,2037.7279,N,08704.0848,W,00.1,201.8,231207,01,W,A"
        ))
    }

    #[test]
    fn any_chunking_gives_the_same_epochs_and_counts() {
        let bytes = format!(
            "{}$GPGGA,garbage*00\r\n{}",
            epoch("193221.00"),
            epoch("193222.00")
        );
        let (whole, stats, epochs) = EpochDecoder::decode_all(bytes.as_bytes(), false);
        let mut d = EpochDecoder::new(false);
        let (mut bytewise, mut bad) = (Vec::new(), 0);
        for b in bytes.as_bytes() {
            d.push(
                Timestamp::default(),
                std::slice::from_ref(b),
                &mut bytewise,
                |_| bad += 1,
            );
        }
        d.finish(Timestamp::default(), &mut bytewise, |_| bad += 1);
        assert_eq!(whole, bytewise);
        assert_eq!((whole.len(), stats.fixes, epochs.epochs), (2, 2, 2));
        assert_eq!((bad, stats.checksum), (1, 1));
    }
}
