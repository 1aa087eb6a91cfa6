// Loads protocol/vectors/*.json and expands their generators (see gen_message_vectors.py).
import { readFileSync } from 'node:fs';

export function loadVectors(file) {
  const url = new URL(`../vectors/${file}`, import.meta.url);
  return JSON.parse(readFileSync(url, 'utf8')).cases;
}

export function loadVectorsFile(file) {
  return JSON.parse(readFileSync(new URL(`../vectors/${file}`, import.meta.url), 'utf8'));
}

export function expandRaw(c) {
  let raw = c.raw;
  if (c.repeat) raw = raw.replace('@@', c.repeat.unit.repeat(c.repeat.count));
  if (c.pad_to) {
    const bytes = Buffer.byteLength(raw, 'utf8');
    if (c.pad_to > bytes) raw += ' '.repeat(c.pad_to - bytes);
  }
  return raw;
}

export const fromHex = (hex) => Uint8Array.from(Buffer.from(hex, 'hex'));
export const toHex = (bytes) => Buffer.from(bytes).toString('hex');
