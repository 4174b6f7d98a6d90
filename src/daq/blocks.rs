//! Blocks of probe samples, the unit the recorder writes as one message
//! (a message per sample would make the file mostly framing). The builder
//! owns the buffers being filled; a finished block is handed out whole and
//! its buffers can be handed back, so a long run allocates a couple of
//! blocks' worth and then nothing.

/// Consecutive samples of the three probes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Block {
    /// Index of the first sample in the run (time = index / sample rate).
    pub first_sample: u64,
    /// Probe A, B and C outputs [V].
    pub probe_a: Vec<f32>,
    pub probe_b: Vec<f32>,
    pub probe_c: Vec<f32>,
    /// Number of samples in which at least one probe was clipped.
    pub clipped: u32,
}

impl Block {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.probe_a.len()
    }

    pub fn is_empty(&self) -> bool {
        self.probe_a.is_empty()
    }
}

/// Accumulates samples into blocks of a fixed size.
#[derive(Debug, Clone)]
pub struct BlockBuilder {
    block_size: usize,
    current: Block,
    spare: Option<Block>,
}

impl BlockBuilder {
    /// A builder whose first sample has index `first_sample` (usually 0).
    /// `block_size` is at least 1.
    pub fn new(block_size: usize, first_sample: u64) -> BlockBuilder {
        let block_size = block_size.max(1);
        BlockBuilder {
            block_size,
            current: Self::empty(block_size, first_sample),
            spare: None,
        }
    }

    pub fn block_size(&self) -> usize {
        self.block_size
    }

    /// Index of the next sample to be pushed.
    pub fn next_sample(&self) -> u64 {
        self.current.first_sample + self.current.len() as u64
    }

    fn empty(block_size: usize, first_sample: u64) -> Block {
        Block {
            first_sample,
            probe_a: Vec::with_capacity(block_size),
            probe_b: Vec::with_capacity(block_size),
            probe_c: Vec::with_capacity(block_size),
            clipped: 0,
        }
    }

    /// Adds one sample; returns the block it completes.
    #[inline]
    pub fn push(&mut self, volts: [f32; 3], clipped: [bool; 3]) -> Option<Block> {
        let b = &mut self.current;
        b.probe_a.push(volts[0]);
        b.probe_b.push(volts[1]);
        b.probe_c.push(volts[2]);
        if clipped.iter().any(|c| *c) {
            b.clipped += 1;
        }
        if b.probe_a.len() >= self.block_size {
            Some(self.take())
        } else {
            None
        }
    }

    /// The partial last block, if any samples are pending.
    pub fn flush(&mut self) -> Option<Block> {
        if self.current.is_empty() {
            None
        } else {
            Some(self.take())
        }
    }

    /// Hands a block's buffers back for reuse once it has been written.
    pub fn recycle(&mut self, mut block: Block) {
        block.probe_a.clear();
        block.probe_b.clear();
        block.probe_c.clear();
        block.clipped = 0;
        self.spare = Some(block);
    }

    fn take(&mut self) -> Block {
        let next = self.next_sample();
        let fresh = match self.spare.take() {
            Some(mut b) => {
                b.first_sample = next;
                b
            }
            None => Self::empty(self.block_size, next),
        };
        std::mem::replace(&mut self.current, fresh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(i: u64) -> ([f32; 3], [bool; 3]) {
        let v = i as f32;
        ([v, -v, 2.0 * v], [i % 7 == 0, false, i % 11 == 0])
    }

    #[test]
    fn blocks_cover_every_sample_once_in_order() {
        let mut b = BlockBuilder::new(100, 0);
        let mut blocks = Vec::new();
        for i in 0..1234 {
            let (v, c) = sample(i);
            if let Some(blk) = b.push(v, c) {
                blocks.push(blk);
            }
        }
        assert_eq!(b.next_sample(), 1234);
        blocks.extend(b.flush());
        assert!(b.flush().is_none());
        assert_eq!(blocks.len(), 13);
        assert_eq!(blocks.last().unwrap().len(), 34);
        let mut next = 0;
        for blk in &blocks {
            assert_eq!(blk.first_sample, next);
            let mut clipped = 0;
            for j in 0..blk.len() {
                let (v, c) = sample(next + j as u64);
                assert_eq!([blk.probe_a[j], blk.probe_b[j], blk.probe_c[j]], v);
                clipped += u32::from(c.iter().any(|x| *x));
            }
            assert_eq!(blk.clipped, clipped);
            next += blk.len() as u64;
        }
        assert_eq!(next, 1234);
    }

    #[test]
    fn recycled_buffers_are_reused_without_reallocating() {
        let mut b = BlockBuilder::new(10, 5);
        let mut first = None;
        for i in 0..10 {
            first = b.push([i as f32; 3], [false; 3]);
        }
        let first = first.unwrap();
        assert_eq!(first.first_sample, 5);
        assert!(first.probe_a.capacity() >= 10);
        let ptr = first.probe_a.as_ptr();
        b.recycle(first);
        // The spare goes into service at the next block boundary.
        let mut second = None;
        for i in 0..10 {
            second = b.push([i as f32; 3], [true, false, false]);
        }
        let second = second.unwrap();
        assert_eq!(second.first_sample, 15);
        assert_eq!(second.clipped, 10);
        b.recycle(second);
        let mut third = None;
        for i in 0..10 {
            third = b.push([i as f32; 3], [false; 3]);
        }
        let third = third.unwrap();
        assert_eq!(third.probe_a.as_ptr(), ptr);
        assert_eq!(third.first_sample, 25);
        assert_eq!(third.clipped, 0);
        assert_eq!(third.len(), 10);
    }
}
